//! Throwaway probe.
use sinkbench_sim::pick_place::{PickPlace, PickPlaceGoal};
use sinkbench_sim::*;
fn main() {
    let assets = SimAssets::load_default().unwrap();
    let id = std::env::args().nth(1).unwrap_or("green_cube".into());
    let mut s = SimSettings::default();
    if let Some(it) = std::env::args().nth(2) { s.solver_iterations = it.parse().unwrap(); }
    let scene = SceneSpec::with_objects(vec![
        PlacedObject::on_counter(&id, 0.0, -0.13, std::env::var("YAW").map(|v| v.parse().unwrap()).unwrap_or(0.3)),
        PlacedObject::on_counter("plate", -0.04, -0.22, 0.0),
    ]);
    let mut w = World::build(&assets, &scene, &s).unwrap();
    let q = w.joint_positions();
    println!("q0 {:?}", q);
    let fk = w.controller().kinematics().forward(&[q[0],q[1],q[2],q[3],q[4],q[5]]);
    println!("fk {:?}\nee {:?}", fk.translation.vector, w.ee_pose().translation.vector);
    println!("pad centre in ee {:?}", w.pad_centre_in_ee());
    let t = std::time::Instant::now();
    w.settle(1.0).unwrap();
    println!("settle 1s: {:?} wall; ee {:?} obj {:?}", t.elapsed(), w.ee_pose().translation.vector, w.object_pose(&id).unwrap().translation.vector);
    let mut pp = PickPlace::new(&w, &assets, PickPlaceGoal{object: id.clone(), place: [-0.04,-0.22,0.886], lift: 0.1, hold: 2.0}).unwrap();
    let t = std::time::Instant::now();
    let mut last = pp.stage();
    let mut n = 0;
    while let Some(a) = pp.act(&w).unwrap() {
        let info = w.step(&a).unwrap();
        n += 1;
        if pp.stage() != last || n % 5 == 0 {
            let o = w.object_pose(&id).unwrap().translation.vector;
            println!("{n:3} {:?} ee {:.3?} obj {:.3?} gap {:.4} contacts {:?} clamp {} tgt_err {:.4}", pp.stage(), w.ee_pose().translation.vector.as_slice(), o.as_slice(), w.gripper_gap(), w.finger_contacts(&id).unwrap(), info.control.clamped,
              (w.controller().target_pose().translation.vector - w.ee_pose().translation.vector).norm());
            last = pp.stage();
        }
        if n > 300 { break; }
    }
    println!("{} steps in {:?} ({:.2} ms/step)", n, t.elapsed(), t.elapsed().as_secs_f64()*1000.0/n as f64);
    println!("final obj {:?} plate {:?}", w.object_pose(&id).unwrap().translation.vector, w.object_pose("plate").unwrap().translation.vector);
}
