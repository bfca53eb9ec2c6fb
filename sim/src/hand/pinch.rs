//! The pinch: thumb and index finger close on whatever is between them until each presses
//! with [`GRIP_FORCE`], and then hold that force, as a person's grip does.
//!
//! The fingers are kinematic, so nothing limits how hard they would squeeze but this loop: it
//! reads each finger's contact force from the last physics substep and closes while the force
//! is below the grip force, backs off while it is well above, and holds in between. The
//! result is the robot gripper's bounded squeeze (its URDF effort) reached another way.

/// Force each finger presses with once it has closed on a toy (N).
pub const GRIP_FORCE: f64 = 4.0;
/// Closing speed of each finger (m/s).
const CLOSE_SPEED: f64 = 0.06;
/// Opening speed of each finger (m/s).
const OPEN_SPEED: f64 = 0.10;
/// Speed at which a finger pressing too hard backs off (m/s).
const BACK_SPEED: f64 = 0.01;
/// A finger backs off above this multiple of the grip force.
const BACK_ABOVE: f64 = 2.0;

/// The two fingers' distances from the pinch centre.
#[derive(Clone, Debug, PartialEq)]
pub struct Pinch {
    /// Distance of each pad's inner face from the pinch centre (m): thumb, index.
    half: [f64; 2],
    /// Gap when open (m): the robot gripper's, so that the expert's finger-room rules hold
    /// for both embodiments.
    open_gap: f64,
}

impl Pinch {
    /// A pinch open or closed, opening to `open_gap` (m).
    pub fn new(open: bool, open_gap: f64) -> Self {
        let h = if open { open_gap / 2.0 } else { 0.0 };
        Self {
            half: [h; 2],
            open_gap,
        }
    }

    /// Distance of each pad's inner face from the pinch centre (m): thumb, index.
    pub fn half_gaps(&self) -> [f64; 2] {
        self.half
    }

    /// Gap between the pads (m).
    pub fn gap(&self) -> f64 {
        self.half[0] + self.half[1]
    }

    /// Advances one substep of `dt` seconds towards open, or closing against the measured
    /// contact `forces` (N) on the thumb and the index finger.
    pub fn update(&mut self, dt: f64, open: bool, forces: [f64; 2]) {
        let open_gap = self.open_gap;
        for (h, f) in self.half.iter_mut().zip(forces) {
            *h = if open {
                (*h + OPEN_SPEED * dt).min(open_gap / 2.0)
            } else if f < GRIP_FORCE {
                (*h - CLOSE_SPEED * dt).max(0.0)
            } else if f > BACK_ABOVE * GRIP_FORCE {
                (*h + BACK_SPEED * dt).min(open_gap / 2.0)
            } else {
                *h
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closes_until_the_grip_force_then_holds_and_backs_off_when_squeezed() {
        const OPEN_GAP: f64 = 0.052;
        let mut p = Pinch::new(true, OPEN_GAP);
        p.update(0.1, false, [0.0, 0.0]);
        let closing = p.gap();
        assert!(closing < OPEN_GAP);
        p.update(0.1, false, [GRIP_FORCE * 1.5, GRIP_FORCE * 1.5]);
        assert_eq!(p.gap(), closing, "holds while the force is in the band");
        p.update(0.1, false, [GRIP_FORCE * 3.0, 0.0]);
        let [thumb, index] = p.half_gaps();
        assert!(thumb > closing / 2.0 && index < closing / 2.0);
        for _ in 0..100 {
            p.update(0.1, true, [10.0, 10.0]);
        }
        assert_eq!(p.gap(), OPEN_GAP);
    }
}
