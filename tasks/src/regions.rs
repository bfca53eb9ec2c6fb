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

/// All named regions. `sink`, `sink_front` and `counter_front` are in the Bridge sink
/// camera's view ([`VIEW_REGIONS`]); the sink's walls hide most of `counter_view`,
/// `counter_right` and `behind_sink`; the other counter regions lie left of the sink (world y < -0.08), in
/// reach but out of that view.
pub fn regions() -> Vec<Region> {
    let c = COUNTER_HEIGHT;
    let [bx, by] = SINK_BASIN_CENTER;
    let [hx, hy] = SINK_BASIN_HALF;
    let [sx, sy, sz] = STOVE_POSITION;
    vec![
        // The visible strip of counter left of the sink: the image's left edge is the line
        // y = x - 0.02 at counter height (ray-cast from the sink camera). It starts 3.6 cm
        // from the sink's outer wall (y = -0.074), so that an open finger fits between the
        // wall and a toy lying along it.
        Region {
            name: "counter_view",
            polygon: vec![
                [-0.19, -0.21],
                [-0.09, -0.11],
                [-0.32, -0.11],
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
        // The counter between the robot's base and the sink, at the bottom of the sink
        // camera's image: in view, for distractors.
        rect("counter_front", -0.012, -0.02, 0.03, 0.09, c),
        // The strip of counter right of the sink, at the image's right edge: the sink's right
        // wall hides the lower half of a small toy there.
        rect("counter_right", -0.28, 0.334, -0.16, 0.35, c),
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
/// Their toys appear in no other suite (the test `new_scene_clutter_is_its_own` checks it), so
/// clutter seen in a new scene is new; they go where the sink camera sees them.
pub const DISTRACTOR_SETS: &[(&str, &[&str], &str)] = &[
    (
        "clutter",
        &["sponge", "cup_large", "milk", "soda_can"],
        VIEW_ANY,
    ),
    (
        "kitchen",
        &["cup_large", "sponge", "soda_can", "duck"],
        VIEW_ANY,
    ),
    ("toys", &["duck", "milk", "soda_can", "sponge"], VIEW_ANY),
];

/// The pseudo-region of distractors: any of [`VIEW_REGIONS`].
pub const VIEW_ANY: &str = "in_view";

/// Regions the sink camera sees whole, where distractors go by default: the basin, the front
/// compartment, and the strip of counter in view in front of the sink. (Not `counter_view`
/// nor `counter_right`: the sink's walls hide all but the tops of toys there.)
pub const VIEW_REGIONS: &[&str] = &["sink", "sink_front", "counter_front"];

/// The everyday toys that stand around in every scene (1 to 3 per trial unless a task says
/// otherwise): toys of the compositional suite, small enough for the regions in view. None
/// is a new object of the new-object axis, nor new-scene clutter.
pub const EVERYDAY_DISTRACTORS: &[&str] = &[
    "carrot",
    "potato",
    "cupcake",
    "salt",
    "pizza",
    "sushi",
    "green_cube",
    "yellow_cube",
    "bottle",
    "green_bottle",
    "spoon",
];

/// Default number of everyday distractors per trial, [min, max].
pub const DEFAULT_DISTRACTOR_COUNT: [u32; 2] = [1, 3];

/// Words an instruction may use for several toys at once.
const GROUP_WORDS: &[(&str, &[&str])] = &[
    ("vegetable", &["carrot", "eggplant", "potato", "corn"]),
    ("fruit", &["banana"]),
    (
        "food",
        &[
            "carrot", "eggplant", "potato", "corn", "banana", "pizza", "sushi", "cupcake",
        ],
    ),
];

/// Words of a name that say which of a kind rather than what it is.
const NOT_NAMING: &[&str] = &["the", "a", "an", "of", "roll", "small", "large", "toy"];

/// Whether an instruction could be read as naming the catalog toy `id` called `name` ("the
/// small cup"): it uses a word of the toy's name or id (singular or plural, colours
/// included, so "the green block" rules out the green bottle too), or a word for a group
/// the toy belongs to ("the vegetables").
pub fn instruction_names(instruction: &str, id: &str, name: &str) -> bool {
    let words: Vec<String> = instruction
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(|w| {
            let w = w.to_lowercase();
            w.strip_suffix('s').map(str::to_string).unwrap_or(w)
        })
        .collect();
    let mut own = name
        .split(|c: char| !c.is_alphanumeric())
        .chain(id.split('_'))
        .map(str::to_lowercase)
        .filter(|w| !w.is_empty() && !NOT_NAMING.contains(&w.as_str()));
    own.any(|w| words.contains(&w))
        || GROUP_WORDS
            .iter()
            .any(|(g, ids)| ids.contains(&id) && words.iter().any(|w| w == g))
}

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
