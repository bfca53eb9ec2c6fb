//! The object catalog: every toy the task suites can place, as data (assets/catalog/objects.yaml).
//!
//! Each entry gives real toy sizes, mass, friction, a collision shape (a SimplerEnv mesh where
//! one exists, else a primitive or compound), how it looks for the renderer, and, for objects
//! that fit the WidowX gripper, a grasp hint (where the fingers close and how wide it is there).
//! Object frames are normalised when a shape is built: the origin is the centre of the bottom of
//! the shape's bounding box, so "resting on a surface at height z" is the pose z.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::asset_path::{resolve_asset, resolve_image};
use crate::error::{Result, SimError};

/// The whole catalog file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CatalogFile {
    /// Format version of the catalog.
    pub version: u32,
    /// The objects.
    pub objects: Vec<ObjectEntry>,
}

/// One object type.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectEntry {
    /// Stable id used by scenes and tasks (`carrot`, `green_cube`...).
    pub id: String,
    /// How instructions and reasoning name it ("the orange carrot").
    pub name: String,
    /// Mass in kg.
    pub mass: f64,
    /// Coulomb friction coefficient.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Collision shape.
    #[serde(with = "serde_yaml::with::singleton_map")]
    pub shape: ShapeSpec,
    /// Appearance for the renderer.
    pub look: Look,
    /// Angular damping (1/s), standing in for rolling resistance and, for plush toys, the
    /// energy a soft body loses as it deforms; Rapier's rigid bodies have neither.
    #[serde(default = "default_damping")]
    pub angular_damping: f64,
    /// Grasp hint, for objects that fit the gripper.
    #[serde(default)]
    pub grasp: Option<GraspHint>,
    /// Where the object comes from and why these numbers.
    #[serde(default)]
    pub source: String,
}

fn default_friction() -> f64 {
    0.5
}

fn default_damping() -> f64 {
    0.3
}

/// A collision shape, sizes in metres.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// Axis-aligned box with full extents.
    Box {
        /// Full size along x, y, z.
        size: [f64; 3],
    },
    /// Upright cylinder (axis z).
    Cylinder {
        /// Radius.
        radius: f64,
        /// Height.
        height: f64,
    },
    /// Sphere.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// Capsule lying along x.
    Capsule {
        /// Radius.
        radius: f64,
        /// Total length including the caps.
        length: f64,
    },
    /// Convex ellipsoid with the given semi-axes.
    Ellipsoid {
        /// Semi-axes along x, y, z.
        radii: [f64; 3],
    },
    /// Wavefront OBJ under assets/, one convex hull per `o` group (as SAPIEN does).
    Mesh {
        /// Path relative to the assets folder.
        path: String,
        /// Uniform scale.
        #[serde(default = "one")]
        scale: f64,
    },
    /// Upright ring (tape roll) made of convex wall segments.
    Ring {
        /// Outer radius.
        outer_radius: f64,
        /// Inner radius.
        inner_radius: f64,
        /// Height.
        height: f64,
        /// Number of wall segments.
        segments: usize,
    },
    /// Open container (bowl, cup, pot): a floor disc and a segmented wall.
    Container {
        /// Outer radius at the rim.
        radius: f64,
        /// Outer height.
        height: f64,
        /// Wall and floor thickness.
        wall: f64,
        /// Number of wall segments.
        segments: usize,
    },
    /// Several parts, each placed in the object frame.
    Compound {
        /// The parts.
        parts: Vec<Part>,
    },
}

fn one() -> f64 {
    1.0
}

/// A placed part of a compound shape.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part {
    /// The part's shape.
    #[serde(with = "serde_yaml::with::singleton_map")]
    pub shape: ShapeSpec,
    /// Translation in the compound's frame.
    #[serde(default)]
    pub offset: [f64; 3],
    /// Rotation as roll, pitch, yaw (R = Rz·Ry·Rx).
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// Appearance: a mesh with texture, or a plain colour.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Look {
    /// sRGB colour, 0..1.
    pub colour: [f64; 3],
    /// Visual mesh under assets/, if any.
    #[serde(default)]
    pub mesh: Option<String>,
    /// Texture image under assets/, if any.
    #[serde(default)]
    pub texture: Option<String>,
}

/// Where and how wide a top-down grasp closes on the object.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspHint {
    /// Grasp point in the shape's own frame as written (primitives are centred on their
    /// origin), metres; [`crate::assets::ObjectModel::grasp_point`] gives it in the object frame.
    pub point: [f64; 3],
    /// Yaw of the finger closing direction in the object frame (0 = fingers close along y).
    #[serde(default)]
    pub yaw: f64,
    /// Width of the object between the finger pads there (must be < 0.052 m, the open gap).
    pub width: f64,
}

/// The loaded catalog, indexed by id.
#[derive(Clone, Debug)]
pub struct Catalog {
    /// Folder that relative asset paths resolve against.
    pub assets_dir: PathBuf,
    /// The catalog file it was read from.
    pub path: PathBuf,
    entries: BTreeMap<String, ObjectEntry>,
}

/// Widest object the open gripper can take between its pads (m): 2·0.037 − 0.022.
pub const MAX_GRASP_WIDTH: f64 = 0.052;

impl Catalog {
    /// Reads `assets/catalog/objects.yaml` under `assets_dir`.
    pub fn load_default(assets_dir: &Path) -> Result<Self> {
        Self::load(&assets_dir.join("catalog/objects.yaml"), assets_dir)
    }

    /// Reads and checks a catalog file.
    pub fn load(path: &Path, assets_dir: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file: CatalogFile = serde_yaml::from_str(&text).map_err(|e| SimError::Catalog {
            path: path.to_path_buf(),
            message: match e.location() {
                Some(l) => format!("line {}, column {}: {e}", l.line(), l.column()),
                None => e.to_string(),
            },
        })?;
        let mut entries = BTreeMap::new();
        for o in file.objects {
            let bad = |m: String| SimError::Catalog {
                path: path.to_path_buf(),
                message: format!("object `{}`: {m}", o.id),
            };
            if !(o.mass.is_finite() && o.mass > 0.0) {
                return Err(bad(format!("mass must be positive, got {}", o.mass)));
            }
            if let Some(g) = &o.grasp {
                if g.width >= MAX_GRASP_WIDTH {
                    return Err(bad(format!(
                        "grasp width {} m does not fit the gripper (< {MAX_GRASP_WIDTH} m)",
                        g.width
                    )));
                }
            }
            check_paths(&o.shape, assets_dir, path).map_err(|e| match e {
                SimError::Mesh { mesh, message, .. } => {
                    bad(format!("{}: {message}", mesh.display()))
                }
                e => e,
            })?;
            if let Some(m) = &o.look.mesh {
                resolve_asset(assets_dir, m).map_err(|e| bad(format!("look.mesh: {e}")))?;
            }
            if let Some(t) = &o.look.texture {
                resolve_image(assets_dir, t).map_err(|e| bad(format!("look.texture: {e}")))?;
            }
            if o.look.colour.iter().any(|c| !(0.0..=1.0).contains(c)) {
                return Err(bad(format!(
                    "look.colour {:?} must be sRGB values in 0..1",
                    o.look.colour
                )));
            }
            if entries.contains_key(&o.id) {
                return Err(bad("duplicate id".into()));
            }
            entries.insert(o.id.clone(), o);
        }
        Ok(Self {
            assets_dir: assets_dir.to_path_buf(),
            path: path.to_path_buf(),
            entries,
        })
    }

    /// The entry for `id`, or an error with the closest known id as a hint.
    pub fn get(&self, id: &str) -> Result<&ObjectEntry> {
        self.entries.get(id).ok_or_else(|| {
            let hint = self
                .entries
                .keys()
                .min_by_key(|k| edit_distance(k, id))
                .map(|k| format!(" (did you mean `{k}`?)"))
                .unwrap_or_default();
            SimError::UnknownObject {
                id: id.to_string(),
                hint,
            }
        })
    }

    /// All entries in id order.
    pub fn iter(&self) -> impl Iterator<Item = &ObjectEntry> {
        self.entries.values()
    }
}

fn check_paths(shape: &ShapeSpec, assets_dir: &Path, catalog: &Path) -> Result<()> {
    match shape {
        ShapeSpec::Mesh { path, .. } => match resolve_asset(assets_dir, path) {
            Ok(_) => Ok(()),
            Err(e) => Err(SimError::Mesh {
                mesh: assets_dir.join(path),
                referenced_by: catalog.to_path_buf(),
                message: e.to_string(),
            }),
        },
        ShapeSpec::Compound { parts } => parts
            .iter()
            .try_for_each(|p| check_paths(&p.shape, assets_dir, catalog)),
        _ => Ok(()),
    }
}

/// Levenshtein distance, for "did you mean" hints.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}
