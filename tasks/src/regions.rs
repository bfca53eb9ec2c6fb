//! Named places of the Toy Sink where objects can start: regions on the counter (clear of the
//! sink, inside the arm's reach), in the sink basin and on the stove, plus the built-in
//! distractor sets of the new-scene axis. World frame, metres; see sim::scene for the layout.

use sinkbench_sim::scene::{
    COUNTER_HEIGHT, SINK_BASIN_CENTER, SINK_BASIN_FLOOR, SINK_BASIN_HALF, STOVE_POSITION,
    STOVE_SIZE,
};

/// A region: a convex polygon (counter-clockwise, world xy) at a surface height.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// Name used in task files.
    pub name: &'static str,
    /// Polygon corners.
    pub polygon: Vec<[f64; 2]>,
    /// Height of the surface objects rest on.
    pub surface: f64,
}

fn rect(name: &'static str, x0: f64, y0: f64, x1: f64, y1: f64, surface: f64) -> Region {
    Region {
        name,
        polygon: vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]],
        surface,
    }
}

/// All named regions. `sink`, `sink_front`, `counter_view` and `behind_sink` are in the
/// Bridge sink camera's view; the other counter regions lie left of the sink (world y < -0.08),
/// in reach but out of that view.
pub fn regions() -> Vec<Region> {
    let c = COUNTER_HEIGHT;
    let [bx, by] = SINK_BASIN_CENTER;
    let [hx, hy] = SINK_BASIN_HALF;
    let [sx, sy, sz] = STOVE_POSITION;
    vec![
        // The visible strip of counter left of the sink: the image's left edge is the line
        // y = x - 0.02 at counter height (ray-cast from the sink camera).
        Region {
            name: "counter_view",
            polygon: vec![
                [-0.18, -0.21],
                [-0.06, -0.09],
                [-0.32, -0.09],
                [-0.32, -0.21],
            ],
            surface: c,
        },
        // The sink's small front compartment (floor 47 mm above the sink's base).
        rect(
            "sink_front",
            -0.195,
            -0.005,
            -0.065,
            0.06,
            sinkbench_sim::scene::SINK_POSITION[2] + 0.047,
        ),
        // The counter behind the sink, at the top of the image, out of reach: for distractors.
        rect("behind_sink", -0.44, -0.05, -0.32, 0.30, c),
        rect("counter_near", -0.02, -0.20, 0.10, -0.10, c),
        rect("counter_far", -0.16, -0.22, -0.04, -0.10, c),
        rect("counter_left", -0.10, -0.32, 0.06, -0.22, c),
        rect("counter", -0.16, -0.32, 0.10, -0.10, c),
        // Behind the sink from the camera, on the robot's right: for distractors.
        rect("counter_back", -0.32, -0.20, -0.18, -0.10, c),
        // The strip between the sink and the stove, sized for the dish rack.
        rect("rack_spot", -0.24, -0.16, -0.12, -0.14, c),
        // Everything left of the sink, reachable or not: where distractors go.
        rect("clutter", -0.34, -0.50, 0.30, -0.09, c),
        // Footprints must lie inside the basin, so its region is the whole flat floor.
        rect(
            "sink",
            bx - hx + 0.005,
            by - hy + 0.005,
            bx + hx - 0.005,
            by + hy - 0.005,
            SINK_BASIN_FLOOR,
        ),
        rect(
            "stove",
            sx - STOVE_SIZE[0] / 2.0 + 0.03,
            sy - STOVE_SIZE[1] / 2.0 + 0.03,
            sx + STOVE_SIZE[0] / 2.0 - 0.03,
            sy + STOVE_SIZE[1] / 2.0 - 0.03,
            sz + STOVE_SIZE[2],
        ),
    ]
}

/// The region named `name`.
pub fn region(name: &str) -> Option<Region> {
    regions().into_iter().find(|r| r.name == name)
}

/// Built-in distractor sets of the new-scene axis: (name, catalog ids, region they go in).
pub const DISTRACTOR_SETS: &[(&str, &[&str], &str)] = &[
    (
        "clutter",
        &["cloth", "spoon", "book", "cup_large"],
        "clutter",
    ),
    ("kitchen", &["pot", "bowl", "spoon", "cup_small"], "clutter"),
    (
        "toys",
        &["plushie_large", "tiger", "banana", "green_cube"],
        "clutter",
    ),
    ("stove_top", &["spoon", "cup_small", "tiger"], "stove"),
];

impl Region {
    /// Whether a point is inside the polygon.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let n = self.polygon.len();
        (0..n).all(|i| {
            let a = self.polygon[i];
            let b = self.polygon[(i + 1) % n];
            (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0.0
        })
    }

    /// Bounding box of the polygon: (min, max).
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        let mut lo = [f64::MAX; 2];
        let mut hi = [f64::MIN; 2];
        for p in &self.polygon {
            for i in 0..2 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        (lo, hi)
    }
}
