//! Checkpoints: the current format stores the strategy's own state under its
//! name; checkpoints written by the previous release (`treeik-checkpoint-1`)
//! are migrated and continue exactly as that release continued them.

mod common;

use treeik_core::evolve::CHECKPOINT_FORMAT;
use treeik_core::{Checkpoint, Engine};

/// `treeik run scenarios/report-example.txt --preset seed --generations 5 --seed 7`, by the previous release.
const OLD_SEED: &str = include_str!("fixtures/checkpoint-1-seed.json");
/// `treeik run scenarios/unreachable.txt --preset fast --generations 5 --seed 7`, by the previous release.
const OLD_FAST: &str = include_str!("fixtures/checkpoint-1-fast.json");

/// Generation, evaluations, best and mean score after `treeik run --resume OLD --generations 10`
/// with the previous release.
const OLD_SEED_RESUMED: (u64, u64, f64, f64) = (15, 14031, 0.03827078395177953, 0.2169919568733904);
/// For `fast`, the same run with the O(edges) Levenberg-Marquardt step (issue 11), whose rounding
/// differs from the old dense solve's, with the first restart's grid programme (a scenario with no
/// exact pose), obstacle contacts in the polish and six random individuals polished per generation
/// instead of two: the same best score (to the last bit but one), 777 more evaluations, a lower
/// mean (the old release: 2,653, mean score 43.63028322141229); and with the polynomial sine and
/// cosine of the batch evaluation (issue 24), whose last bits differ from the C library's: the same
/// best score to the last bit, 9 fewer evaluations (3,430 before), the mean 4e-10 off.
const OLD_FAST_RESUMED: (u64, u64, f64, f64) = (15, 3421, 11.219039327976875, 37.497745129315575);

#[test]
fn old_checkpoints_are_migrated_and_continue_as_the_old_release_did() {
    for (text, strategy, preset, expected) in [
        (OLD_SEED, "report", "report", OLD_SEED_RESUMED),
        (OLD_FAST, "fast", "fast", OLD_FAST_RESUMED),
    ] {
        let cp = Checkpoint::from_json(text, "old.ckpt").unwrap();
        assert_eq!(cp.format, CHECKPOINT_FORMAT);
        assert_eq!(cp.strategy, strategy);
        let mut engine = Engine::resume(cp).unwrap();
        assert_eq!(engine.config().preset, preset, "old names are replaced");
        assert_eq!(engine.config().selection, "idea");
        assert_eq!(engine.generation(), 5);
        engine.run(10);
        let last = engine.history().last().unwrap();
        assert_eq!(
            (
                engine.generation(),
                engine.evaluations(),
                last.best_score,
                last.mean_score
            ),
            expected,
            "{strategy}"
        );
        // Written back in the current format, with the new names.
        let json = engine.checkpoint().to_json();
        assert!(json.contains(&format!("\"strategy\":\"{strategy}\"")));
        assert!(json.contains(CHECKPOINT_FORMAT));
        assert!(!json.contains("\"seed\":\"") && !json.contains("\"selection\":\"seed\""));
    }
}

#[test]
fn an_unknown_format_is_refused_naming_its_version() {
    let text = OLD_SEED.replace("treeik-checkpoint-1", "treeik-checkpoint-0");
    let err = Checkpoint::from_json(&text, "x.ckpt")
        .unwrap_err()
        .to_string();
    assert!(err.contains("x.ckpt"), "{err}");
    assert!(err.contains("\"treeik-checkpoint-0\""), "{err}");
    assert!(err.contains(CHECKPOINT_FORMAT), "{err}");
    let err = Checkpoint::from_json("{\"population\": []}", "y.ckpt")
        .unwrap_err()
        .to_string();
    assert!(err.contains("format"), "{err}");
}

#[test]
fn a_strategy_state_that_does_not_fit_is_refused() {
    let cp = Checkpoint::from_json(OLD_FAST, "old.ckpt").unwrap();
    let mut wrong = cp.clone();
    wrong.state = serde_json::json!({"constructed": "yes"});
    let err = Engine::resume(wrong).unwrap_err().to_string();
    assert!(err.contains("fast"), "{err}");
    let mut unknown = cp;
    unknown.strategy = "nope".into();
    let err = Engine::resume(unknown).unwrap_err().to_string();
    assert!(err.contains("unknown strategy \"nope\""), "{err}");
    assert!(err.contains("report, fast"), "{err}");
}

#[test]
fn an_old_checkpoint_for_an_edited_scenario_is_refused() {
    let edited = OLD_SEED.replace("\\nRR 1 0 360\\n", "\\nRR 1.5 0 360\\n");
    assert_ne!(edited, OLD_SEED);
    let err = Checkpoint::from_json(&edited, "old.ckpt")
        .unwrap_err()
        .to_string();
    assert!(err.contains("fingerprint"), "{err}");
}

#[test]
fn a_parameter_added_since_the_checkpoint_takes_its_presets_value() {
    // A checkpoint written before `generations_per_level` existed: every preset's value of a
    // parameter is what the code did before it, so the run continues exactly as it would have.
    for (text, preset) in [(OLD_SEED, "report"), (OLD_FAST, "fast")] {
        let full = Checkpoint::from_json(text, "old.ckpt").unwrap();
        let mut doc: serde_json::Value = serde_json::from_str(&full.to_json()).unwrap();
        let config = doc["config"].as_object_mut().unwrap();
        assert!(config.remove("generations_per_level").is_some());
        let older = Checkpoint::from_json(&doc.to_string(), "older.ckpt").unwrap();
        assert_eq!(
            older.config.generations_per_level,
            treeik_core::Config::of_preset(preset)
                .unwrap()
                .generations_per_level
        );
        let (mut a, mut b) = (
            Engine::resume(full.clone()).unwrap(),
            Engine::resume(older).unwrap(),
        );
        a.run(3);
        b.run(3);
        assert_eq!(common::trace(&a), common::trace(&b), "{preset}");
        assert_eq!(a.population(), b.population(), "{preset}");
    }
    // Whichever parameter is missing, it takes the value of the checkpoint's own preset.
    for (text, preset) in [(OLD_SEED, "report"), (OLD_FAST, "fast")] {
        let own = treeik_core::Config::of_preset(preset)
            .unwrap()
            .to_json_map();
        for name in treeik_core::evolve::params::names() {
            let mut doc: serde_json::Value =
                serde_json::from_str(&Checkpoint::from_json(text, "old.ckpt").unwrap().to_json())
                    .unwrap();
            doc["config"].as_object_mut().unwrap().remove(name);
            let older = Checkpoint::from_json(&doc.to_string(), "older.ckpt").unwrap();
            assert_eq!(
                older.config.to_json_map()[name],
                own[name],
                "{preset}: {name}"
            );
        }
    }
    // A parameter the table does not know is still refused, by name.
    let mut doc: serde_json::Value = serde_json::from_str(OLD_SEED).unwrap();
    doc["config"]["populaton"] = serde_json::json!(3);
    let err = Checkpoint::from_json(&doc.to_string(), "x.ckpt")
        .unwrap_err()
        .to_string();
    assert!(err.contains("populaton"), "{err}");
}
