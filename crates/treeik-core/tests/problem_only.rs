//! `Problem` is the only way to evaluate during a run (docs/extending.md,
//! "A strategy in Rust"): it gives no evaluator out (a `compile_fail` example
//! in `evolve/problem.rs` checks that), and nothing outside `problem.rs`
//! touches the evaluation counter or records evaluations by hand.

use std::fs;
use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).expect("the source folder reads") {
        let path = entry.expect("a folder entry").path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The lines of the core's and the binding's sources (outside `problem.rs`)
/// that contain `needle`, as `file:line`.
fn lines_with(needle: &str) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    sources(&root.join("src"), &mut files);
    sources(&root.join("../treeik-py/src"), &mut files);
    assert!(files.len() > 20, "the sources were found");
    let mut hits = Vec::new();
    for file in files {
        if file.ends_with("evolve/problem.rs") {
            continue;
        }
        let text = fs::read_to_string(&file).expect("a source file reads");
        for (k, line) in text.lines().enumerate() {
            if line.contains(needle) && !line.trim_start().starts_with("//") {
                hits.push(format!("{}:{}", file.display(), k + 1));
            }
        }
    }
    hits
}

#[test]
fn nothing_outside_problem_rs_records_evaluations() {
    assert_eq!(lines_with(".record("), Vec::<String>::new());
    assert_eq!(lines_with("evaluations.fetch_add"), Vec::<String>::new());
    // The one place allowed to set the counter: a resumed run continues from its checkpoint's count.
    let set: Vec<String> = lines_with("set_evaluations");
    assert!(
        set.iter().all(|l| l.contains("evolve/engine.rs")),
        "{set:?}"
    );
}

#[test]
fn nothing_asks_a_problem_for_its_evaluator() {
    assert_eq!(lines_with("problem.evaluator()"), Vec::<String>::new());
    assert_eq!(lines_with("problem().evaluator()"), Vec::<String>::new());
}
