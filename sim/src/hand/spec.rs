//! What a scene says about its embodiment: the WidowX (the default), or a human hand with its
//! look and its way of moving, both drawn per episode by the data collector from the trial seed.

use serde::{Deserialize, Serialize};

/// Who acts in a scene.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Embodiment {
    /// The WidowX 250 S on its base behind the sink.
    #[default]
    Robot,
    /// A floating human hand and forearm; the robot is absent.
    Hand(HandSpec),
}

/// Where the forearm comes from: the shoulder it points back to lies outside the sink
/// camera's view on that side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HandEntry {
    /// From the front edge of the counter, beside the camera, where the robot stands.
    Front,
    /// From the robot's left (world -y, over the stove).
    Left,
    /// From the robot's right (world +y).
    Right,
}

impl HandEntry {
    /// The shoulder point (world frame, m) the forearm points back to.
    pub fn shoulder(self) -> [f64; 3] {
        match self {
            HandEntry::Front => [0.42, 0.10, 0.98],
            HandEntry::Left => [-0.05, -0.45, 1.10],
            HandEntry::Right => [-0.05, 0.65, 1.10],
        }
    }
}

/// One episode's hand: its look and its motion style.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandSpec {
    /// Skin colour, sRGB 0..1.
    pub skin: [f64; 3],
    /// Sleeve colour, sRGB 0..1.
    pub sleeve: [f64; 3],
    /// Where the forearm enters the view from.
    pub entry: HandEntry,
    /// Largest sideways deviation of a reach from the straight line (m): people do not move
    /// their hands along straight lines. It fades to nothing near the target.
    #[serde(default = "default_wobble")]
    pub wobble: f64,
    /// Phases (rad) of the deviation's three components, so that each episode curves its own
    /// way.
    #[serde(default)]
    pub wobble_phase: [f64; 3],
    /// Time constant of the hand's pursuit of its target (s): the lag of a smooth human reach.
    #[serde(default = "default_lag")]
    pub lag: f64,
}

fn default_wobble() -> f64 {
    0.012
}

fn default_lag() -> f64 {
    0.05
}

impl Default for HandSpec {
    fn default() -> Self {
        Self {
            skin: [0.80, 0.62, 0.50],
            sleeve: [0.20, 0.30, 0.55],
            entry: HandEntry::Front,
            wobble: default_wobble(),
            wobble_phase: [0.0; 3],
            lag: default_lag(),
        }
    }
}

impl HandSpec {
    /// Checks that every number is finite and in range.
    pub fn validate(&self) -> Result<(), String> {
        let colours = self.skin.iter().chain(&self.sleeve);
        if colours
            .clone()
            .any(|c| !c.is_finite() || !(0.0..=1.0).contains(c))
        {
            return Err("hand colours must lie in 0..1".into());
        }
        if !(self.wobble.is_finite() && (0.0..=0.05).contains(&self.wobble)) {
            return Err(format!("hand wobble {} is outside 0..0.05 m", self.wobble));
        }
        if !(self.lag.is_finite() && (0.0..=0.5).contains(&self.lag)) {
            return Err(format!("hand lag {} is outside 0..0.5 s", self.lag));
        }
        if self.wobble_phase.iter().any(|p| !p.is_finite()) {
            return Err("hand wobble phases must be finite".into());
        }
        Ok(())
    }
}
