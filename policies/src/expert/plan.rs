//! Where the scripted expert releases each object: a destination of the task's plan
//! ([`crate::task`]) turned into a release point from the live state. The runner derives the
//! plan from the task's scoring stages.

use crate::error::Result;
use crate::observation::Privileged;
pub use crate::task::{Destination, GraspHint, ObjectInfo, PlannedMove, TaskPlan};

/// Objects lower than this (m) are flat: another can be set down on them.
const FLAT: f64 = 0.02;
/// Clearance kept from an area's edge and from the toys already in it (m).
const AREA_MARGIN: f64 = 0.01;
/// Spots tried in an area: this many steps each way from its centre, along each axis.
const AREA_STEPS: i32 = 3;

/// The release point `[x, y, surface height]` of moving `object` to `to`, from the live state;
/// None for a hold.
pub fn release_point(
    state: &Privileged,
    plan: &TaskPlan,
    object: &str,
    to: &Destination,
) -> Result<Option<[f64; 3]>> {
    Ok(match to {
        Destination::Hold => None,
        Destination::On(t) => {
            let o = state.object(t)?;
            let c = (o.aabb_lo + o.aabb_hi) / 2.0;
            Some([c.x, c.y, o.aabb_hi.z])
        }
        Destination::Inside(t) => {
            let o = state.object(t)?;
            let c = (o.aabb_lo + o.aabb_hi) / 2.0;
            // A container's floor is a few millimetres above its lowest point.
            Some([c.x, c.y, o.aabb_lo.z + 0.006])
        }
        Destination::Area {
            centre,
            half,
            floor,
            ..
        } => {
            // The free spot nearest the centre: a toy already put there (the first of two
            // vegetables) is not a floor to set the next one on.
            let m = state.object(object)?;
            let mh = (m.aabb_hi - m.aabb_lo) / 2.0;
            let others: Vec<[f64; 4]> = state
                .objects
                .iter()
                .filter(|o| o.name != object && o.aabb_hi.z - o.aabb_lo.z > FLAT)
                .map(|o| [o.aabb_lo.x, o.aabb_lo.y, o.aabb_hi.x, o.aabb_hi.y])
                .collect();
            let room = [
                (half[0] - mh.x - AREA_MARGIN).max(0.0),
                (half[1] - mh.y - AREA_MARGIN).max(0.0),
            ];
            let mut spots: Vec<[f64; 2]> = Vec::new();
            for i in -AREA_STEPS..=AREA_STEPS {
                for j in -AREA_STEPS..=AREA_STEPS {
                    let f = |k: i32, r: f64| k as f64 / AREA_STEPS as f64 * r;
                    spots.push([centre[0] + f(i, room[0]), centre[1] + f(j, room[1])]);
                }
            }
            let d = |p: &[f64; 2]| (p[0] - centre[0]).hypot(p[1] - centre[1]);
            spots.sort_by(|a, b| d(a).total_cmp(&d(b)));
            // Overlap (m^2, margins included) of the toy set down at `p` with those there.
            let overlap = |p: &[f64; 2]| -> f64 {
                let (lo, hi) = ([p[0] - mh.x, p[1] - mh.y], [p[0] + mh.x, p[1] + mh.y]);
                others
                    .iter()
                    .map(|a| {
                        let w = (hi[0].min(a[2] + AREA_MARGIN) - lo[0].max(a[0] - AREA_MARGIN))
                            .max(0.0);
                        let h = (hi[1].min(a[3] + AREA_MARGIN) - lo[1].max(a[1] - AREA_MARGIN))
                            .max(0.0);
                        w * h
                    })
                    .sum()
            };
            // The nearest clear spot; in a crowded area, the least crowded one.
            let p = spots
                .iter()
                .min_by(|a, b| overlap(a).total_cmp(&overlap(b)))
                .copied()
                .unwrap_or(*centre);
            Some([p[0], p[1], *floor])
        }
        Destination::NextTo {
            reference,
            max_dist,
        } => {
            let r = state.object(reference)?;
            let m = state.object(object)?;
            let rc = (r.aabb_lo + r.aabb_hi) / 2.0;
            // Beside the reference, the gap a third of the allowed distance, on the free side
            // nearest the robot (the robot stands at +x): free of fixtures and other objects.
            let rh = (r.aabb_hi - r.aabb_lo) / 2.0;
            let mh = (m.aabb_hi - m.aabb_lo) / 2.0;
            let gap = max_dist / 3.0;
            let sides = [
                [rc.x + rh.x + mh.x + gap, rc.y],
                [rc.x, rc.y - rh.y - mh.y - gap],
                [rc.x, rc.y + rh.y + mh.y + gap],
                [rc.x - rh.x - mh.x - gap, rc.y],
            ];
            let free = |p: &[f64; 2]| {
                let (lo, hi) = ([p[0] - mh.x, p[1] - mh.y], [p[0] + mh.x, p[1] + mh.y]);
                let overlaps =
                    |a: [f64; 4]| lo[0] < a[2] && hi[0] > a[0] && lo[1] < a[3] && hi[1] > a[1];
                !plan.keep_out.iter().any(|k| overlaps(*k))
                    && !state
                        .objects
                        .iter()
                        // Flat things (a cloth, a towel) can be set down on.
                        .filter(|o| {
                            o.name != object && o.name != r.name && o.aabb_hi.z - o.aabb_lo.z > FLAT
                        })
                        .any(|o| overlaps([o.aabb_lo.x, o.aabb_lo.y, o.aabb_hi.x, o.aabb_hi.y]))
            };
            let base = state.base_pose.translation.vector.xy();
            let mut order: Vec<&[f64; 2]> = sides.iter().collect();
            order.sort_by(|a, b| {
                let d = |p: &[f64; 2]| (nalgebra::Vector2::new(p[0], p[1]) - base).norm();
                d(a).total_cmp(&d(b))
            });
            let p = *order.iter().find(|p| free(p)).copied().unwrap_or(order[0]);
            Some([p[0], p[1], r.aabb_lo.z])
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::ObjectState;
    use nalgebra::{Isometry3, Vector3};

    fn toy(name: &str, lo: [f64; 3], hi: [f64; 3]) -> ObjectState {
        ObjectState {
            name: name.into(),
            pose: Isometry3::translation((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, lo[2]),
            aabb_lo: Vector3::from(lo),
            aabb_hi: Vector3::from(hi),
            grasped: false,
        }
    }

    fn plan() -> TaskPlan {
        TaskPlan {
            moves: Vec::new(),
            objects: Vec::new(),
            carry_clearance: 1.0,
            keep_out: Vec::new(),
            obstacles: Vec::new(),
            finger_reach: 0.036,
        }
    }

    #[test]
    fn a_toy_goes_to_a_free_spot_of_an_area_not_onto_the_toy_already_there() {
        // A 14 cm basin centred at (0, 0); a 6 x 4 cm toy sits on its centre.
        let sink = Destination::Area {
            name: "sink".into(),
            centre: [0.0, 0.0],
            half: [0.07, 0.07],
            floor: 0.0,
        };
        let mut state = Privileged {
            base_pose: Isometry3::identity(),
            objects: vec![
                toy("first", [-0.03, -0.02, 0.0], [0.03, 0.02, 0.04]),
                toy("second", [0.5, 0.5, 0.0], [0.53, 0.53, 0.03]),
            ],
            truth: None,
        };
        let p = release_point(&state, &plan(), "second", &sink)
            .unwrap()
            .unwrap();
        // The second (3 x 3 cm) lands clear of the first and inside the basin.
        let (h, first) = (0.015, &state.objects[0]);
        let overlaps_x = p[0] - h < first.aabb_hi.x && p[0] + h > first.aabb_lo.x;
        let overlaps_y = p[1] - h < first.aabb_hi.y && p[1] + h > first.aabb_lo.y;
        assert!(!(overlaps_x && overlaps_y), "{p:?} lands on the first toy");
        assert!(
            p[0].abs() + h <= 0.07 && p[1].abs() + h <= 0.07,
            "{p:?} outside"
        );
        // An empty basin: its centre.
        state.objects.remove(0);
        let p = release_point(&state, &plan(), "second", &sink)
            .unwrap()
            .unwrap();
        assert_eq!(p, [0.0, 0.0, 0.0]);
    }
}
