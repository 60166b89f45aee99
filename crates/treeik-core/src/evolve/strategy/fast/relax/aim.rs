//! Completing a relaxed problem's pose: each dropped leaf aimed at its target
//! from where the pose puts its joint, turned to the nearest direction clear
//! of the obstacles.

use crate::evolve::problem::Counted;
use crate::evolve::strategy::fast::limits::LIMITS;
use crate::geometry::{Point, Segment};

/// Aim each dropped leaf of `pose` (`relax::Relaxed::dropped`; its angle is the
/// fallback's, which may cross an obstacle once its joint has moved) at its
/// target from where the pose puts its joint, within its limits, turned by
/// `LIMITS.aim_step` at a time, either way, to the nearest direction whose edge
/// meets no obstacle (left as it was if none is clear). Evaluates the pose
/// once through `counted` (not at all if nothing was dropped).
pub fn aim_dropped(counted: &Counted<'_>, dropped: &[usize], pose: &mut [f64]) {
    if dropped.is_empty() {
        return;
    }
    let scene = counted.scene();
    let sc = scene.scenario();
    let tree = &sc.tree;
    let mut buf = counted.buffer();
    counted.evaluate(pose, &mut buf);
    let mut scratch = scene.index().scratch();
    let turns = (180.0 / LIMITS.aim_step) as usize;
    for &e in dropped {
        let Some(leaf) = tree.leaf_index(e) else {
            continue;
        };
        let (origin, parent_dir) = match tree.parent(e) {
            Some(p) => (buf.ends[p], buf.dirs[p]),
            None => (sc.start, 0.0),
        };
        let edge = &tree.edges()[e];
        let want = crate::angle::direction(origin, sc.targets[leaf]);
        // The joint angle nearest the middle of the range (a parent direction is
        // a sum of angles, any multiple of 360 off), then clamped onto a limit.
        let mid = if edge.is_free() {
            edge.min + 180.0
        } else {
            0.5 * (edge.min + edge.max)
        };
        let clear = (0..=turns)
            .flat_map(|k| [k as f64 * LIMITS.aim_step, -(k as f64) * LIMITS.aim_step])
            .map(|turn| {
                let raw = want + turn - parent_dir;
                edge.clamp_angle(mid + crate::angle::shortest_difference(mid, raw))
            })
            .find(|&rel| {
                let (sn, cs) = crate::angle::sin_cos_deg(parent_dir + rel);
                let end = Point::new(origin.x + edge.length * sn, origin.y + edge.length * cs);
                let seg = Segment::new(origin, end);
                scene.index().count_meeting(&seg, &mut scratch) == 0
            });
        if let Some(rel) = clear {
            pose[e] = rel;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::{Evaluator, Objective};
    use crate::evolve::problem::Problem;
    use crate::scenario::Scenario;

    #[test]
    fn a_dropped_leaf_is_aimed_at_its_target_past_the_obstacles() {
        // L points up from (5, 5) to (5, 6); LR's target lies 2 to the right of its joint.
        let open = "10\n10\n5 5\n4 7\n7 6\nL 1 0 360\nLL 1 0 360\nLR 1 0 360\n";
        let walled = format!("{open}5.5 5.8 5.5 6.2\n");
        for (text, want) in [(open.to_string(), 90.0), (walled, 115.0)] {
            let sc = std::sync::Arc::new(Scenario::parse(&text, "aim").unwrap());
            let ev = Evaluator::new(sc.clone(), Objective::Linear, false);
            let problem = Problem::new(ev.clone(), Some(1)).unwrap();
            let lr = sc.tree.edges().iter().position(|e| e.path == "LR").unwrap();
            let mut pose = vec![0.0, 10.0, 180.0];
            problem.counting(|c| aim_dropped(c, &[lr], &mut pose));
            assert_eq!(problem.evaluations(), 1, "one evaluation, counted");
            // Straight at it where nothing is in the way; past the wall (which
            // clears it beyond 21.8 degrees either way) the nearest 5-degree turn.
            assert!((pose[lr] - want).abs() < 1e-9, "{}", pose[lr]);
            assert_eq!(pose[..2], [0.0, 10.0], "the other edges stay");
            let mut buf = ev.buffer();
            ev.evaluate(&pose, &mut buf);
            assert_eq!(buf.violations, 0);
        }
    }

    #[test]
    fn a_limited_dropped_leaf_is_aimed_whatever_turn_its_parent_has_made() {
        // L at 350 degrees; LR, limited to +-45 degrees, has its target straight
        // ahead of L: the joint angle is 0 (the directions differ by -360).
        let (sn, cs) = crate::angle::sin_cos_deg(350.0);
        let ahead = Point::new(5.0 + 2.0 * sn, 5.0 + 2.0 * cs);
        let text = format!(
            "10\n10\n5 5\n4 7\n{:?} {:?}\nL 1 0 360\nLL 1 0 360\nLR 1 -45 45\n",
            ahead.x, ahead.y
        );
        let sc = std::sync::Arc::new(Scenario::parse(&text, "aim").unwrap());
        let ev = Evaluator::new(sc.clone(), Objective::Linear, false);
        let problem = Problem::new(ev.clone(), Some(1)).unwrap();
        let mut pose = vec![350.0, 0.0, 30.0];
        assert_eq!(
            problem.counting(|c| {
                aim_dropped(c, &[2], &mut pose);
                c.made()
            }),
            1
        );
        assert!(pose[2].abs() < 1e-9, "{}", pose[2]);
        let mut buf = ev.buffer();
        ev.evaluate(&pose, &mut buf);
        assert!(buf.ends[2].distance(ahead) < 1e-9);
        // Nothing dropped: nothing evaluated, nothing changed.
        let before = pose.clone();
        problem.counting(|c| aim_dropped(c, &[], &mut pose));
        assert_eq!(problem.evaluations(), 1);
        assert_eq!(pose, before);
    }
}
