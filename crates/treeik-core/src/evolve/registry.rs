//! Named plugins: every operator kind, the strategies and the presets keep a
//! list of entries, and a name (or a documented alias) picks one; an unknown
//! name is refused with the valid list.

use super::config::config_error;
use crate::error::{cut, Result};

/// One registered plugin: its name, older names still accepted, one help line,
/// and how to build it.
pub struct Entry<B> {
    /// The name the CLI, config JSON, GUI and checkpoints use.
    pub name: &'static str,
    /// Other names accepted on input (never written).
    pub aliases: &'static [&'static str],
    /// One line on what it does.
    pub help: &'static str,
    /// Builds the plugin.
    pub build: B,
}

/// The names of `registry`'s entries, in order.
pub fn names<B>(registry: &[Entry<B>]) -> Vec<&'static str> {
    registry.iter().map(|e| e.name).collect()
}

/// The entry of `registry` called `name` or one of its aliases; the error names
/// `field` and lists the valid names (`kind` says what is being chosen).
pub fn find<'a, B>(
    registry: &'a [Entry<B>],
    field: &str,
    kind: &str,
    name: &str,
) -> Result<&'a Entry<B>> {
    registry
        .iter()
        .find(|e| e.name == name || e.aliases.contains(&name))
        .ok_or_else(|| {
            config_error(
                field,
                format!(
                    "unknown {kind} \"{}\"; choose one of: {}",
                    cut(name),
                    names(registry).join(", ")
                ),
            )
        })
}
