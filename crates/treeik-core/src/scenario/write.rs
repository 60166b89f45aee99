//! Writing a scenario back as text, in the format it was read from.

use super::Scenario;
use std::fmt::Write;

/// Shortest text that reads back as exactly the same `f64`.
fn num(v: f64) -> String {
    let s = format!("{v}");
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

impl Scenario {
    /// The scenario as scenario-file text; parsing it gives back an equal scenario.
    pub fn to_text(&self) -> String {
        self.to_text_with_header(&[format!("treeik scenario (written from {})", self.name)])
    }

    /// As [`Scenario::to_text`], with `header` (one comment line each) instead
    /// of the line naming where the scenario came from.
    pub fn to_text_with_header(&self, header: &[String]) -> String {
        let mut out = String::new();
        for h in header {
            let _ = writeln!(out, "# {}", h.replace(['\n', '\r'], " "));
        }
        let _ = writeln!(
            out,
            "# board width\n{}\n# board height\n{}",
            num(self.width),
            num(self.height)
        );
        let _ = writeln!(
            out,
            "# start point\n{} {}",
            num(self.start.x),
            num(self.start.y)
        );
        let paths: std::collections::HashSet<&str> =
            self.tree.edges().iter().map(|e| e.path.as_str()).collect();
        let mut leaves: Vec<&str> = paths
            .iter()
            .copied()
            .filter(|p| {
                !paths.contains(format!("{p}L").as_str())
                    && !paths.contains(format!("{p}R").as_str())
            })
            .collect();
        // Sorted, paths of L and R are in depth-first order: the leaves left to right.
        leaves.sort_unstable();
        let _ = writeln!(
            out,
            "# targets, one per leaf, left to right: {}",
            leaves.join(" ")
        );
        for t in &self.targets {
            let _ = writeln!(out, "{} {}", num(t.x), num(t.y));
        }
        let _ = writeln!(out, "# edges: path length min max");
        for e in self.tree.edges() {
            let _ = writeln!(
                out,
                "{} {} {} {}",
                e.path,
                num(e.length),
                num(e.min),
                num(e.max)
            );
        }
        let _ = writeln!(out, "# obstacles: x1 y1 x2 y2");
        for o in &self.obstacles {
            let _ = writeln!(
                out,
                "{} {} {} {}",
                num(o.a.x),
                num(o.a.y),
                num(o.b.x),
                num(o.b.y)
            );
        }
        out
    }
}
