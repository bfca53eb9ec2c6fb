//! Turning a task and a trial seed into an episode: a scene the simulator can build, plus the
//! appearance the renderer will draw.
//!
//! Trial seeds are a stable hash of (run seed, task id, task version, trial index), so a trial
//! has the same layout on every machine and thread count. Placements are rejection-sampled: an
//! object is redrawn while it overlaps another (parry3d distance queries, with the task's
//! minimum separation), touches a fixture, leaves its region, or, for objects the robot must
//! pick, has a grasp the arm cannot reach. A placement that never succeeds is an error naming
//! the constraint that rejected it most.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::parry::query;
use rapier3d::prelude::{Pose, SharedShape, Vector};
use sinkbench_sim::math::iso_to_pose;
use sinkbench_sim::math::top_down;
use sinkbench_sim::scene::*;
use sinkbench_sim::{PlacedObject, SceneSpec, SimAssets};

use crate::error::TaskError;
use crate::regions::{instruction_names, region, DISTRACTOR_SETS, VIEW_ANY, VIEW_REGIONS};
use crate::resolve::{StartPlace, Task, TaskObject};
use crate::spec::Role;

/// Samples tried per object before the placement is declared infeasible.
pub const MAX_ATTEMPTS: usize = 300;

/// What the renderer varies per trial (new-scene axis): the renderer's own look.
pub use sinkbench_sim::render::Look as Appearance;

/// One trial of a task, ready to simulate.
#[derive(Clone, Debug)]
pub struct Episode {
    /// Task id.
    pub task: String,
    /// Task version.
    pub version: u32,
    /// Trial index.
    pub trial: u32,
    /// The trial's seed.
    pub seed: u64,
    /// Instruction (the task's, or a paraphrase when asked for).
    pub instruction: String,
    /// What to build.
    pub scene: SceneSpec,
    /// What to draw.
    pub appearance: Appearance,
}

/// FNV-1a, 64 bit: a hash whose value is fixed by its definition, unlike std's.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The seed of trial `trial` of a task in a run.
pub fn trial_seed(run_seed: u64, task_id: &str, version: u32, trial: u32) -> u64 {
    fnv1a(format!("sinkbench/{run_seed}/{task_id}/{version}/{trial}").as_bytes())
}

/// Samples trial `trial` of `task` in a run seeded with `run_seed`.
pub fn sample_episode(
    task: &Task,
    assets: &SimAssets,
    run_seed: u64,
    trial: u32,
) -> Result<Episode, TaskError> {
    let seed = trial_seed(run_seed, &task.id, task.version, trial);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let fixtures = fixture_shapes(assets);
    let mut placed: Vec<Placed> = Vec::new();
    for o in &task.objects {
        let (pose, shape) = place_one(task, assets, o, &placed, &fixtures, &mut rng)?;
        placed.push((o.clone(), pose, shape));
    }

    // The new-scene axis's clutter, then the everyday distractors; a layout where too few fit
    // is drawn again (the task's own toys stay).
    // The last try keeps as many as fit: a crowded view shows fewer, and the trial still runs.
    let own = placed.len();
    for attempt in 1..=DISTRACTOR_LAYOUTS {
        let strict = attempt < DISTRACTOR_LAYOUTS;
        match place_all_distractors(task, assets, &mut placed, &fixtures, &mut rng, strict) {
            Ok(()) => break,
            Err(e) if !strict => return Err(e),
            Err(_) => placed.truncate(own),
        }
    }
    let v = &task.variation;
    let pick = |list: &Vec<[f64; 3]>, rng: &mut ChaCha8Rng, default: [f64; 3]| {
        if list.is_empty() {
            default
        } else {
            list[rng.random_range(0..list.len())]
        }
    };
    let pick_path = |list: &Vec<String>, rng: &mut ChaCha8Rng, assets: &SimAssets| {
        (!list.is_empty()).then(|| {
            let rel = &list[rng.random_range(0..list.len())];
            // Checked at load time (resolve); resolved again so a run reads only inside assets/.
            sinkbench_sim::asset_path::resolve_image(&assets.dir, rel)
                .unwrap_or_else(|_| assets.dir.join(rel))
        })
    };
    let base = Appearance::default();
    let appearance = Appearance {
        counter_colour: pick(&v.counter_colours, &mut rng, base.counter_colour),
        wall_colour: pick(&v.wall_colours, &mut rng, base.wall_colour),
        light_intensity: v
            .light_intensity
            .map(|[a, b]| rng.random_range(a..=b))
            .unwrap_or(base.light_intensity),
        light_azimuth: v
            .light_azimuth
            .map(|[a, b]| rng.random_range(a..=b))
            .unwrap_or(base.light_azimuth),
        overlay: None,
        // Drawn last, and only when listed, so that tasks without textures keep their draws.
        counter_texture: pick_path(&v.counter_textures, &mut rng, assets),
        wall_texture: pick_path(&v.wall_textures, &mut rng, assets),
        camera_offset: match v.camera_jitter {
            Some(j) => {
                let (p, r) = (j.position, j.rotation.to_radians());
                std::array::from_fn(|i| {
                    let m = if i < 3 { p } else { r };
                    if m > 0.0 {
                        rng.random_range(-m..=m)
                    } else {
                        0.0
                    }
                })
            }
            None => [0.0; 6],
        },
    };

    let objects = placed
        .iter()
        .map(|(o, pose, _)| {
            let t = pose.translation.vector;
            let (_, _, yaw) = pose.rotation.euler_angles();
            PlacedObject {
                name: o.name.clone(),
                id: o.id.clone(),
                position: [t.x, t.y, t.z],
                rpy: [0.0, 0.0, yaw],
            }
        })
        .collect();
    Ok(Episode {
        task: task.id.clone(),
        version: task.version,
        trial,
        seed,
        instruction: task.instruction.clone(),
        scene: SceneSpec::with_objects(objects),
        appearance,
    })
}

/// Layouts of distractors tried for the asked-for minimum; the last keeps as many as fit.
pub const DISTRACTOR_LAYOUTS: usize = 5;

/// Places the new-scene clutter of the task's sets, then its everyday distractors.
fn place_all_distractors(
    task: &Task,
    assets: &SimAssets,
    placed: &mut Vec<Placed>,
    fixtures: &[(Pose, SharedShape)],
    rng: &mut ChaCha8Rng,
    strict: bool,
) -> Result<(), TaskError> {
    let v = &task.variation;
    if !v.distractors.is_empty() {
        let set_name = &v.distractors[rng.random_range(0..v.distractors.len())];
        let (_, ids, region_name) = DISTRACTOR_SETS
            .iter()
            .find(|(n, _, _)| n == set_name)
            .copied()
            .unwrap_or(("", &[], VIEW_ANY));
        let pool: Vec<String> = ids
            .iter()
            .filter(|id| may_distract(task, assets, id))
            .map(|id| id.to_string())
            .collect();
        let [lo, hi] = v.distractor_count.unwrap_or([1, ids.len() as u32]);
        let hi = hi.min(pool.len() as u32);
        let n = rng.random_range(lo.min(hi)..=hi) as usize;
        let regions: Vec<String> = if region_name == VIEW_ANY {
            VIEW_REGIONS.iter().map(|r| r.to_string()).collect()
        } else {
            vec![region_name.to_string()]
        };
        let want = [if strict { lo.min(hi) as usize } else { 0 }, n];
        place_distractors(task, assets, (&pool, &regions, want), placed, fixtures, rng)?;
    }
    let d = &task.distractors;
    if d.count[1] > 0 {
        let n = rng.random_range(d.count[0]..=d.count[1]) as usize;
        let want = [if strict { d.count[0] as usize } else { 0 }, n];
        place_distractors(
            task,
            assets,
            (&d.pool, &d.regions, want),
            placed,
            fixtures,
            rng,
        )?;
    }
    Ok(())
}

/// Whether the catalog toy `id` may stand in a task's scene as a distractor: it is none of
/// the task's own toys, and the instruction could not name it.
fn may_distract(task: &Task, assets: &SimAssets, id: &str) -> bool {
    !task.objects.iter().any(|o| o.id == id)
        && assets
            .catalog
            .get(id)
            .is_ok_and(|e| !instruction_names(&task.instruction, id, &e.name))
}

/// Gap kept between a distractor and the toys to be picked or set down beside (m): the open
/// fingers reach about 3.1 cm either side of a grasp, so a distractor this far off never
/// sits under them. Targets keep only the task's minimum separation: a toy is released over
/// a target's middle.
pub const DISTRACTOR_CLEARANCE: f64 = 0.04;

/// One placed object: what it is, where, and its collision shape.
type Placed = (TaskObject, Isometry3<f64>, SharedShape);

/// Places up to `want[1]` toys drawn without replacement from `pool`, each in the first of
/// its shuffled `regions` where it fits; a toy that fits nowhere is passed over for the next.
/// Fewer than `want[0]` placed is an error naming the last toy that did not fit.
fn place_distractors(
    task: &Task,
    assets: &SimAssets,
    (pool, regions, want): (&[String], &[String], [usize; 2]),
    placed: &mut Vec<Placed>,
    fixtures: &[(Pose, SharedShape)],
    rng: &mut ChaCha8Rng,
) -> Result<(), TaskError> {
    let mut pool: Vec<&String> = pool.iter().collect();
    let mut count = 0;
    let mut last_err = None;
    while count < want[1] && !pool.is_empty() {
        let id = pool.remove(rng.random_range(0..pool.len()));
        let mut order: Vec<&String> = regions.iter().collect();
        for i in (1..order.len()).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        let k = placed
            .iter()
            .filter(|(o, _, _)| o.role == Role::Distractor)
            .count();
        for r in order {
            let d = TaskObject {
                name: format!("distractor_{k}_{id}"),
                id: id.clone(),
                role: Role::Distractor,
                place: StartPlace::Region(r.clone()),
                yaw: [-std::f64::consts::PI, std::f64::consts::PI],
            };
            match place_one(task, assets, &d, placed, fixtures, rng) {
                Ok((pose, shape)) => {
                    placed.push((d, pose, shape));
                    count += 1;
                    break;
                }
                Err(e) => last_err = Some(e),
            }
        }
    }
    match last_err {
        Some(e) if count < want[0] => Err(e),
        _ => Ok(()),
    }
}

/// Fixture shapes that objects must not start inside: the sink and the stove.
fn fixture_shapes(assets: &SimAssets) -> Vec<(Pose, SharedShape)> {
    let f = |x: f64| x as f32;
    let sink = Pose::from_translation(Vector::new(
        f(SINK_POSITION[0]),
        f(SINK_POSITION[1]),
        f(SINK_POSITION[2]),
    ));
    let mut out: Vec<(Pose, SharedShape)> = assets
        .sink
        .iter()
        .map(|(p, s)| (sink * *p, s.clone()))
        .collect();
    out.push((
        Pose::from_translation(Vector::new(
            f(STOVE_POSITION[0]),
            f(STOVE_POSITION[1]),
            f(STOVE_POSITION[2] + STOVE_SIZE[2] / 2.0),
        )),
        SharedShape::cuboid(
            f(STOVE_SIZE[0] / 2.0),
            f(STOVE_SIZE[1] / 2.0),
            f(STOVE_SIZE[2] / 2.0),
        ),
    ));
    out
}

fn place_one(
    task: &Task,
    assets: &SimAssets,
    o: &TaskObject,
    placed: &[Placed],
    fixtures: &[(Pose, SharedShape)],
    rng: &mut ChaCha8Rng,
) -> Result<(Isometry3<f64>, SharedShape), TaskError> {
    let model = assets.object(&o.id)?;
    let shape = SharedShape::compound(model.parts.clone());
    let mut rejections: BTreeMap<String, usize> = BTreeMap::new();
    for _ in 0..MAX_ATTEMPTS {
        let yaw = rng.random_range(o.yaw[0]..=o.yaw[1]);
        let (x, y, z, base) = match &o.place {
            StartPlace::Region(name) => {
                let r = region(name).ok_or_else(|| TaskError::Infeasible {
                    path: task.path.clone(),
                    task: task.id.clone(),
                    object: o.name.clone(),
                    attempts: 0,
                    constraint: format!("unknown region `{name}`"),
                })?;
                let (rlo, rhi) = r.bounds();
                let (mut lo, mut hi) = (rlo, rhi);
                // Where the whole footprint must fit, draw the centre only where it can: every
                // footprint point w needs rlo <= centre + w <= rhi.
                if (r.surface - COUNTER_HEIGHT).abs() > 1e-9 {
                    let (c, s) = (yaw.cos(), yaw.sin());
                    for [fx, fy] in footprint(&model.parts) {
                        let (wx, wy) = (c * fx - s * fy, s * fx + c * fy);
                        lo = [lo[0].max(rlo[0] - wx), lo[1].max(rlo[1] - wy)];
                        hi = [hi[0].min(rhi[0] - wx), hi[1].min(rhi[1] - wy)];
                    }
                    if lo[0] > hi[0] || lo[1] > hi[1] {
                        *rejections
                            .entry("its footprint leaves its region".into())
                            .or_default() += 1;
                        continue;
                    }
                }
                let p = [
                    rng.random_range(lo[0]..=hi[0]),
                    rng.random_range(lo[1]..=hi[1]),
                ];
                if !r.contains(p) {
                    *rejections
                        .entry(format!("outside region `{name}`"))
                        .or_default() += 1;
                    continue;
                }
                (p[0], p[1], r.surface, None)
            }
            StartPlace::Rect([x0, y0, x1, y1]) => (
                rng.random_range(*x0..=*x1),
                rng.random_range(*y0..=*y1),
                COUNTER_HEIGHT,
                None,
            ),
            StartPlace::Polygon(_) => {
                let Some(r) = area_of(&o.place) else { continue };
                let (lo, hi) = r.bounds();
                let p = [
                    rng.random_range(lo[0]..=hi[0]),
                    rng.random_range(lo[1]..=hi[1]),
                ];
                if !r.contains(p) {
                    *rejections.entry("outside its polygon".into()).or_default() += 1;
                    continue;
                }
                (p[0], p[1], COUNTER_HEIGHT, None)
            }
            StartPlace::On(base) => {
                let (bobj, bpose, _) =
                    placed
                        .iter()
                        .find(|(b, _, _)| &b.name == base)
                        .ok_or_else(|| TaskError::Infeasible {
                            path: task.path.clone(),
                            task: task.id.clone(),
                            object: o.name.clone(),
                            attempts: 0,
                            constraint: format!("`{base}` is not placed"),
                        })?;
                let bmodel = assets.object(&bobj.id)?;
                let (blo, bhi) = sinkbench_sim::shapes::parts_aabb(&bmodel.parts);
                let spread = 0.25 * ((bhi.x - blo.x).min(bhi.y - blo.y) as f64);
                let bt = bpose.translation.vector;
                (
                    bt.x + rng.random_range(-spread..=spread),
                    bt.y + rng.random_range(-spread..=spread),
                    bt.z + bmodel.height + 0.001,
                    Some(base.clone()),
                )
            }
        };
        let pose = Isometry3::from_parts(
            Translation3::new(x, y, z + 0.0005),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        );
        let gp = iso_to_pose(&pose);
        // In the sink or on the stove the whole footprint must lie on that floor; on the
        // counter the centre is enough, and the fixture check below keeps toys off the sink.
        if let Some(area) = area_of(&o.place).filter(|a| (a.surface - COUNTER_HEIGHT).abs() > 1e-9)
        {
            let inside = footprint(&model.parts).iter().all(|c| {
                let w = pose * nalgebra::Point3::new(c[0], c[1], 0.0);
                area.contains([w.x, w.y])
            });
            if !inside {
                *rejections
                    .entry("its footprint leaves its region".into())
                    .or_default() += 1;
                continue;
            }
        }
        // Other objects (not the one it stands on); distractors keep clear of the task's own.
        let gap = |p: &TaskObject, pshape: &SharedShape| match (o.role, p.role) {
            (Role::Distractor, Role::Distractor) => task.min_separation,
            // A toy to be picked turns about its grasp as it rises and sweeps about its
            // half-length: a long one keeps distractors that far off.
            (Role::Distractor, Role::Source) => {
                let h = pshape.compute_local_aabb().half_extents();
                task.min_separation
                    .max(DISTRACTOR_CLEARANCE)
                    .max(h.x.max(h.y) as f64)
            }
            // Released toys land over a target's middle; beside a reference, in the gap.
            (Role::Distractor, Role::Reference) => task.min_separation.max(DISTRACTOR_CLEARANCE),
            _ => task.min_separation,
        };
        let clash = placed.iter().find(|(p, ppose, pshape)| {
            if base.as_deref() == Some(p.name.as_str()) {
                return false;
            }
            let d = query::distance(&iso_to_pose(ppose), pshape.as_ref(), &gp, shape.as_ref())
                .map(|d| d.distance)
                .unwrap_or(0.0);
            (d as f64) < gap(p, pshape)
        });
        if let Some((p, _, pshape)) = clash {
            *rejections
                .entry(format!(
                    "closer than {:.3} m to `{}`",
                    gap(p, pshape),
                    p.name
                ))
                .or_default() += 1;
            continue;
        }
        // Regions in the sink or on the stove rest on those fixtures by design.
        if base.is_none() && (z - COUNTER_HEIGHT).abs() < 1e-9 {
            let hit = fixtures.iter().any(|(fp, fs)| {
                query::distance(fp, fs.as_ref(), &gp, shape.as_ref())
                    .map(|d| d.distance)
                    .unwrap_or(0.0)
                    < 0.003
            });
            if hit {
                *rejections
                    .entry("touches the sink or the stove".into())
                    .or_default() += 1;
                continue;
            }
        }
        if o.role == Role::Distractor && !in_view(&pose, &model.parts, model.height) {
            *rejections
                .entry("it leaves the sink camera's image".into())
                .or_default() += 1;
            continue;
        }
        if o.role == Role::Source {
            if let Some(g) = model.grasp() {
                let point = pose * nalgebra::Point3::from(g.point);
                if !reachable(assets, point.coords) {
                    *rejections
                        .entry("its grasp is out of the arm's reach".into())
                        .or_default() += 1;
                    continue;
                }
            }
        }
        return Ok((pose, shape));
    }
    let constraint = rejections
        .into_iter()
        .max_by_key(|(_, n)| *n)
        .map(|(c, n)| format!("{c} ({n} of {MAX_ATTEMPTS} samples)"))
        .unwrap_or_else(|| "no sample".into());
    Err(TaskError::Infeasible {
        path: task.path.clone(),
        task: task.id.clone(),
        object: o.name.clone(),
        attempts: MAX_ATTEMPTS,
        constraint,
    })
}

/// Margin a distractor keeps from the sink camera image's edges (fraction of its width), so
/// that a few millimetres of camera jitter keep it whole in view.
const VIEW_MARGIN: f64 = 0.03;

/// Whether an object at `pose` lies whole inside the sink camera's image: its footprint at
/// its bottom and at its top projects inside, [`VIEW_MARGIN`] from the edges.
fn in_view(pose: &Isometry3<f64>, parts: &[(Pose, SharedShape)], height: f64) -> bool {
    let cam = sinkbench_sim::render::Camera::bridge_sink(&robot_base_pose());
    let (w, h) = (cam.width as f64, cam.height as f64);
    let m = VIEW_MARGIN * w;
    footprint(parts).iter().all(|[x, y]| {
        [0.0, height].iter().all(|z| {
            let p = pose * nalgebra::Point3::new(*x, *y, *z);
            cam.project(&p)
                .is_some_and(|([u, v], _)| u >= m && u <= w - m && v >= m && v <= h - m)
        })
    })
}

/// Whether a top-down grasp at `point` (world) and 8 cm above it are reachable.
pub fn reachable(assets: &SimAssets, point: Vector3<f64>) -> bool {
    let base = robot_base_pose();
    let q0: [f64; 6] = std::array::from_fn(|i| SINK_INIT_QPOS[i]);
    [0.0, 0.08].iter().all(|dz| {
        let p = base
            .inverse_transform_point(&(point + Vector3::new(0.0, 0.0, 0.004 + dz)).into())
            .coords;
        let target = top_down(p, p.y.atan2(p.x));
        assets
            .kinematics
            .solve_ik(&target, &q0, &Default::default())
            .converged
    })
}

/// The area an object's footprint must stay in, for region, rectangle and polygon places.
fn area_of(place: &StartPlace) -> Option<crate::regions::Region> {
    match place {
        StartPlace::Region(name) => region(name),
        StartPlace::Rect([x0, y0, x1, y1]) => Some(crate::regions::Region {
            name: "rect",
            polygon: vec![[*x0, *y0], [*x1, *y0], [*x1, *y1], [*x0, *y1]],
            surface: COUNTER_HEIGHT,
        }),
        StartPlace::Polygon(corners) => Some(crate::regions::Region {
            name: "polygon",
            polygon: corners.clone(),
            surface: COUNTER_HEIGHT,
        }),
        StartPlace::On(_) => None,
    }
}

/// Extreme points of an object's shape in 16 horizontal directions (object frame, xy): its
/// footprint, tighter than a bounding box for round toys.
fn footprint(parts: &[(Pose, SharedShape)]) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for k in 0..16 {
        let a = std::f32::consts::TAU * k as f32 / 16.0;
        let dir = Vector::new(a.cos(), a.sin(), 0.0);
        let best = parts
            .iter()
            .filter_map(|(p, s)| {
                let local = p.rotation.inverse() * dir;
                let pt = s.as_support_map()?.local_support_point(local);
                Some(p.transform_point(pt))
            })
            .max_by(|x, y| x.dot(dir).total_cmp(&y.dot(dir)));
        if let Some(b) = best {
            out.push([b.x as f64, b.y as f64]);
        }
    }
    out
}
