//! ECoT's movement primitives and its labelling rule
//! (`scripts/generate_embodied_data/primitive_movements.py`).
//!
//! The label of step t comes from proprio states, not actions: `diff = state[t+3] - state[t]`
//! over `[x, y, z, roll, pitch, yaw, gripper]`; if the L1 norm of the xyz part exceeds
//! 3 x threshold it is rescaled to exactly that; the rotations are divided by 10; each
//! component above +threshold or below -threshold fires. Roll and pitch both read as "tilt"
//! (pitch when roll does not fire).
//!
//! One deviation, for the top-down grasps the scripted expert uses: the rotation part of the
//! difference is the Bridge Euler angles of the relative rotation `R[t+3] R[t]^-1`, not the
//! difference of the two Euler triples. The two agree for small rotations away from pitch
//! = ±90°, where the triples themselves are singular.

use nalgebra::Isometry3;

use crate::geometry::rotation_to_euler;

/// ECoT's threshold.
pub const THRESHOLD: f64 = 0.03;

/// A movement primitive: the sign of each of ECoT's dimensions
/// `[x, y, z, tilt, (pitch), rotate, gripper]`, index 4 folded into 3.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Primitive(pub [i8; 7]);

const NAMES: [(&str, &str); 7] = [
    ("backward", "forward"),
    ("right", "left"),
    ("down", "up"),
    ("tilt down", "tilt up"),
    ("", ""),
    ("rotate clockwise", "rotate counterclockwise"),
    ("close gripper", "open gripper"),
];

impl Primitive {
    /// "stop": nothing fires.
    pub const STOP: Primitive = Primitive([0; 7]);

    /// ECoT's string for it (`describe_move`).
    pub fn describe(&self) -> String {
        let v = self.folded();
        let pick = |i: usize| match v[i] {
            -1 => Some(NAMES[i].0),
            1 => Some(NAMES[i].1),
            _ => None,
        };
        let xyz: Vec<&str> = (0..3).filter_map(pick).collect();
        let mut parts: Vec<String> = Vec::new();
        if !xyz.is_empty() {
            parts.push(format!("move {}", xyz.join(" ")));
        }
        for i in [3, 5, 6] {
            if let Some(w) = pick(i) {
                parts.push(w.to_string());
            }
        }
        if parts.is_empty() {
            "stop".into()
        } else {
            parts.join(", ")
        }
    }

    /// With pitch folded into tilt, as `describe_move` does.
    pub fn folded(&self) -> [i8; 7] {
        let mut v = self.0;
        if v[3] == 0 {
            v[3] = v[4];
        }
        v[4] = 0;
        v
    }

    /// Reads a primitive back from text: ECoT's own strings and the sentence style the released
    /// checkpoint writes ("Move right up, while keeping the gripper closed."). None when the
    /// text names no movement and is not "stop".
    pub fn parse(text: &str) -> Option<Primitive> {
        let t: String = text
            .to_lowercase()
            .chars()
            .map(|c| if c.is_alphanumeric() { c } else { ' ' })
            .collect();
        let words: Vec<&str> = t.split_whitespace().collect();
        let has = |w: &str| words.contains(&w);
        let mut v = [0i8; 7];
        let mut any = false;
        let mut set = |i: usize, s: i8| {
            v[i] = s;
            any = true;
        };
        if has("forward") || has("forwards") {
            set(0, 1);
        }
        if has("backward") || has("backwards") || has("back") {
            set(0, -1);
        }
        if has("left") {
            set(1, 1);
        }
        if has("right") {
            set(1, -1);
        }
        let tilt = words.iter().position(|w| *w == "tilt");
        let after =
            |k: Option<usize>, w: &str| k.map(|k| words.get(k + 1) == Some(&w)).unwrap_or(false);
        let tilt_up = after(tilt, "up");
        let tilt_down = after(tilt, "down");
        let ups = words.iter().filter(|w| **w == "up").count() - tilt_up as usize;
        let downs = words.iter().filter(|w| **w == "down").count() - tilt_down as usize;
        if ups > 0 {
            set(2, 1);
        }
        if downs > 0 {
            set(2, -1);
        }
        if tilt_up {
            set(3, 1);
        }
        if tilt_down {
            set(3, -1);
        }
        if has("counterclockwise") || has("anticlockwise") {
            set(5, 1);
        } else if has("clockwise") {
            set(5, -1);
        }
        // "close gripper", "closing the gripper"; but "keeping the gripper closed" is no change.
        let keeping = has("keeping") || has("keep") || has("while");
        if (has("close") || has("closing")) && has("gripper") && !keeping {
            set(6, -1);
        }
        if (has("open") || has("opening")) && has("gripper") && !keeping {
            set(6, 1);
        }
        if any || has("stop") {
            Some(Primitive(v))
        } else {
            None
        }
    }
}

/// ECoT's `classify_movement` on a 7-D state difference.
pub fn classify_movement(diff: [f64; 7]) -> Primitive {
    let mut d = diff;
    let l1: f64 = d[..3].iter().map(|v| v.abs()).sum();
    if l1 > 3.0 * THRESHOLD {
        for v in &mut d[..3] {
            *v *= 3.0 * THRESHOLD / l1;
        }
    }
    for v in &mut d[3..6] {
        *v /= 10.0;
    }
    Primitive(std::array::from_fn(|i| {
        if d[i] > THRESHOLD {
            1
        } else if d[i] < -THRESHOLD {
            -1
        } else {
            0
        }
    }))
}

/// The difference from state `a` to state `b` (end-effector pose in the base frame, gripper).
pub fn state_diff(a: &(Isometry3<f64>, f64), b: &(Isometry3<f64>, f64)) -> [f64; 7] {
    let dp = b.0.translation.vector - a.0.translation.vector;
    let [r, p, y] = rotation_to_euler(&(b.0.rotation * a.0.rotation.inverse()));
    [dp.x, dp.y, dp.z, r, p, y, b.1 - a.1]
}

/// The primitive of every step of a trajectory of states (state t+3 minus state t, shorter
/// windows at the end, the last label repeated as ECoT does).
pub fn label_primitives(states: &[(Isometry3<f64>, f64)]) -> Vec<Primitive> {
    let n = states.len();
    if n == 0 {
        return Vec::new();
    }
    let mut out: Vec<Primitive> = (0..n.saturating_sub(1))
        .map(|t| classify_movement(state_diff(&states[t], &states[(t + 3).min(n - 1)])))
        .collect();
    let last = out.last().copied().unwrap_or(Primitive::STOP);
    out.push(last);
    out
}
