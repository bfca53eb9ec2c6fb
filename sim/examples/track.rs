//! Throwaway tracking probe.
use sinkbench_sim::*;
fn env(k: &str, d: f64) -> f64 { std::env::var(k).ok().map(|v| v.parse().unwrap()).unwrap_or(d) }
fn main() {
    let assets = SimAssets::load_default().unwrap();
    let mut s = SimSettings::default();
    s.solver_iterations = env("ITER", 4.0) as usize;
    s.arm_stiffness = [env("KP", 2000.0); 6];
    s.arm_damping = [env("KD", 40.0); 6];
    s.interpolation_fraction = env("FRAC", 0.7);
    s.physics_hz = env("HZ", 500.0);
    let mut w = World::build(&assets, &SceneSpec::default(), &s).unwrap();
    w.settle(0.4).unwrap();
    let seq: Vec<[f64;7]> = vec![[0.0,0.0,0.04,0.0,0.0,0.0,1.0];2].into_iter().chain(vec![[0.0,0.0,-0.026,0.0,0.0,0.0,1.0];2]).into_iter()
        .chain(vec![[0.028,0.04,0.0,0.0,0.0,0.0,1.0];4])
        .chain(vec![[0.0,0.0,0.0,0.08,0.0,0.2,1.0];4])
        .chain(vec![[-0.028,-0.04,0.04,-0.08,-0.09,-0.2,0.0];4]).collect();
    let mut worst = (0.0f64, 0.0f64);
    let t = std::time::Instant::now();
    for a in &seq {
        let info = w.step(&Action::EeDelta(*a)).unwrap();
        let tgt = *w.controller().target_pose();
        let ee = w.ee_pose();
        let pe = (tgt.translation.vector - ee.translation.vector).norm();
        let re = tgt.rotation.angle_to(&ee.rotation).to_degrees();
        worst = (worst.0.max(pe), worst.1.max(re));
        if std::env::var("V").is_ok() { println!("pe {:.2} mm re {:.2} deg clamp {}", pe*1000.0, re, info.control.clamped); }
    }
    println!("worst {:.2} mm {:.2} deg; {:.2} ms/step", worst.0*1000.0, worst.1, t.elapsed().as_secs_f64()*1000.0/seq.len() as f64);
}
