//! Checkpoints: everything needed to continue a run bit-identically, as JSON.
//! The shared state (population, counters, history) is stored as it is; each
//! strategy's own state under `"strategy": name, "state": ...`. Older formats
//! are migrated on load, or refused with a message naming their version. A
//! parameter added to the table after a checkpoint was written takes the value
//! of the checkpoint's preset (a new parameter's preset values keep what the
//! code did before it existed), so older checkpoints still resume.

use super::config::Config;
use super::preset;
use super::problem::{Cancel, LoadPhase, Loaded};
use super::stats::Statistics;
use crate::error::{cut, cut_to, Error, Result};
use crate::scenario::Scenario;
use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::cell::Cell;

/// Version tag of the checkpoint format written.
pub const CHECKPOINT_FORMAT: &str = "treeik-checkpoint-2";

/// Older formats read (and migrated) on load.
pub const MIGRATED_FORMATS: [&str; 1] = ["treeik-checkpoint-1"];

/// Everything needed to continue a run bit-identically (JSON-serialisable).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint {
    /// Format marker and version.
    pub format: String,
    /// A fingerprint of the scenario (its canonical text), so a checkpoint is not
    /// resumed on another scenario.
    pub scenario_fingerprint: String,
    /// The scenario's name when saved (for messages).
    pub scenario_name: String,
    /// The scenario itself, as scenario-file text, so a checkpoint resumes on its own.
    pub scenario_text: String,
    /// Parameters.
    pub config: Config,
    /// Seed.
    pub seed: u64,
    /// Generation reached.
    pub generation: u64,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Seconds stepped so far.
    pub seconds: f64,
    /// The population's angles, best first.
    pub population: Vec<Vec<f64>>,
    /// Statistics per generation.
    pub history: Vec<Statistics>,
    /// The strategy's registry name.
    pub strategy: String,
    /// The strategy's own state (what [`super::Strategy::save`] returned).
    pub state: Value,
    /// A cancel cut the drawing of the initial population short: `population`
    /// holds the individuals drawn so far (generation 0) and the next step draws
    /// the rest. Written only when true.
    #[serde(default, skip_serializing_if = "is_false")]
    pub initial_incomplete: bool,
    /// The run's population held fewer individuals than its size when saved
    /// (the fast strategy before a construction that fell short filled it);
    /// without it a short population is refused, whatever the strategy.
    /// Written only when true.
    #[serde(default, skip_serializing_if = "is_false")]
    pub short_population: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// A stable fingerprint of a scenario and the walls setting: FNV-1a of the
/// lines of its text that are not comments (so wording of the comments does not matter).
pub fn fingerprint(scenario: &Scenario, walls: bool) -> String {
    content_fingerprint(&scenario.to_text(), walls)
}

fn fnv(bytes: impl Iterator<Item = u8>) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    format!("{h:016x}")
}

/// [`fingerprint`] of scenario text written by [`Scenario::to_text`].
fn content_fingerprint(text: &str, walls: bool) -> String {
    let content = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .flat_map(|l| l.bytes().chain([b'\n']));
    fnv(content.chain([walls as u8]))
}

/// The fingerprint `treeik-checkpoint-1` used: FNV-1a of the whole text after its first line.
fn legacy_fingerprint(text: &str, walls: bool) -> String {
    let body = text.find('\n').map_or("", |p| &text[p + 1..]);
    fnv(body.bytes().chain([walls as u8]))
}

impl Checkpoint {
    /// The checkpoint as JSON text (floats round-trip exactly).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a checkpoint always serialises")
    }

    /// Read a checkpoint from JSON text; `source` names it in errors. A
    /// `treeik-checkpoint-1` document (with its `fast` field) is migrated.
    pub fn from_json(text: &str, source: &str) -> Result<Checkpoint> {
        match Self::from_json_cancellable(text, source, &[], &Cancel::new())? {
            Loaded::Ready(cp) => Ok(cp),
            Loaded::Interrupted { .. } => unreachable!("a fresh token never fires"),
        }
    }

    /// As [`Checkpoint::from_json`], looking at `cancel` before every individual of
    /// the population is read (the bulk of a large checkpoint's text): once it fires,
    /// the reading stops there and nothing is kept ([`Loaded::Interrupted`]).
    ///
    /// The population is read straight into its angles, in one pass over the
    /// text; everything else goes through a JSON value (migrated, completed).
    /// Top-level members named in `skip` (a front end's own additions, such as the
    /// output files `treeik run` remembers) are passed over unread.
    pub fn from_json_cancellable(
        text: &str,
        source: &str,
        skip: &[&str],
        cancel: &Cancel,
    ) -> Result<Loaded<Checkpoint>> {
        let bad = |m: String| Error::Document {
            source: source.into(),
            message: m,
        };
        let read = Rows {
            cancel,
            read: Cell::new(0),
            interrupted: Cell::new(false),
        };
        let mut de = serde_json::Deserializer::from_str(text);
        let parsed = Members { rows: &read, skip }
            .deserialize(&mut de)
            .and_then(|m| de.end().map(|()| m));
        if read.interrupted.get() {
            return Ok(Loaded::Interrupted {
                phase: LoadPhase::Reading,
                individuals: read.read.get(),
            });
        }
        let (members, population) =
            parsed.map_err(|e| bad(format!("not a valid checkpoint: {}", quoted_cut(&e))))?;
        let mut doc = Value::Object(members);
        let format = doc
            .get("format")
            .and_then(Value::as_str)
            .ok_or_else(|| bad("not a valid checkpoint: no \"format\" field".into()))?
            .to_string();
        if format == MIGRATED_FORMATS[0] {
            migrate_1(&mut doc).map_err(bad)?;
        } else if format != CHECKPOINT_FORMAT {
            return Err(bad(format!(
                "unknown format \"{}\" (this treeik reads {CHECKPOINT_FORMAT} and migrates {})",
                cut(&format),
                MIGRATED_FORMATS.join(", ")
            )));
        }
        complete_config(&mut doc);
        if population.is_some() {
            doc["population"] = Value::Array(Vec::new()); // read already, put back below
        }
        let mut cp: Checkpoint = serde_json::from_value(doc)
            .map_err(|e| bad(format!("not a valid checkpoint: {}", quoted_cut(&e))))?;
        if let Some(p) = population {
            cp.population = p;
        }
        Ok(Loaded::Ready(cp))
    }
}

/// A JSON reader's message with every quoted token (between backticks or double
/// quotes) cut to 40 characters, and the whole to 1,000: a 5,000,000-character
/// name in a checkpoint makes a short message.
fn quoted_cut(e: &dyn std::fmt::Display) -> String {
    let text = e.to_string();
    let mut out = String::new();
    let mut token = String::new();
    let mut open: Option<char> = None;
    for ch in text.chars() {
        match open {
            Some(q) if ch == q => {
                out.push_str(&cut(&token));
                out.push(ch);
                token.clear();
                open = None;
            }
            Some(_) => token.push(ch),
            None => {
                out.push(ch);
                if ch == '`' || ch == '"' {
                    open = Some(ch);
                }
            }
        }
    }
    out.push_str(&cut(&token));
    cut_to(&out, 1000).into_owned()
}

/// A JSON value read as [`Value`] is, except that an object with a repeated
/// key is refused (a JSON value reader would keep the last one silently).
struct Unique;

impl<'de> DeserializeSeed<'de> for Unique {
    type Value = Value;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Unique {
    type Value = Value;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> std::result::Result<Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<Value, E> {
        Ok(Value::String(v.to_owned()))
    }
    fn visit_string<E: de::Error>(self, v: String) -> std::result::Result<Value, E> {
        Ok(Value::String(v))
    }
    fn visit_unit<E: de::Error>(self) -> std::result::Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_none<E: de::Error>(self) -> std::result::Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_some<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Value, D::Error> {
        d.deserialize_any(Unique)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Value, A::Error> {
        let mut out = Vec::new();
        while let Some(v) = seq.next_element_seed(Unique)? {
            out.push(v);
        }
        Ok(Value::Array(out))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<Value, A::Error> {
        let mut out = serde_json::Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if out.contains_key(&key) {
                return Err(de::Error::custom(format!(
                    "duplicate key \"{}\"",
                    cut(&key)
                )));
            }
            let v = map.next_value_seed(Unique)?;
            out.insert(key, v);
        }
        Ok(Value::Object(out))
    }
}

/// A checkpoint's top-level members: the population's angles read by [`Rows`],
/// those named in `skip` passed over, every other member as a JSON value. A
/// repeated key, at the top or in any object inside, is refused.
struct Members<'a, 'c> {
    rows: &'a Rows<'c>,
    skip: &'a [&'a str],
}

type Parts = (serde_json::Map<String, Value>, Option<Vec<Vec<f64>>>);

impl<'de> DeserializeSeed<'de> for Members<'_, '_> {
    type Value = Parts;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Parts, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for Members<'_, '_> {
    type Value = Parts;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a checkpoint (a JSON object)")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<Parts, A::Error> {
        let mut members = serde_json::Map::new();
        let mut population = None;
        let mut seen = std::collections::HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            if !seen.insert(key.clone()) {
                return Err(de::Error::custom(format!(
                    "duplicate key \"{}\"",
                    cut(&key)
                )));
            }
            if key == "population" {
                population = Some(map.next_value_seed(self.rows)?);
            } else if self.skip.contains(&key.as_str()) {
                map.next_value::<de::IgnoredAny>()?;
            } else {
                members.insert(key, map.next_value_seed(Unique)?);
            }
        }
        Ok((members, population))
    }
}

/// Reads the population (a list of angle lists), looking at the cancel token
/// before every individual; a fired token ends the reading with an error and
/// `interrupted` set.
struct Rows<'c> {
    cancel: &'c Cancel,
    read: Cell<usize>,
    interrupted: Cell<bool>,
}

impl<'de> DeserializeSeed<'de> for &Rows<'_> {
    type Value = Vec<Vec<f64>>;
    fn deserialize<D: Deserializer<'de>>(
        self,
        d: D,
    ) -> std::result::Result<Vec<Vec<f64>>, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for &Rows<'_> {
    type Value = Vec<Vec<f64>>;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a list of angle lists")
    }
    fn visit_seq<A: SeqAccess<'de>>(
        self,
        mut seq: A,
    ) -> std::result::Result<Vec<Vec<f64>>, A::Error> {
        let mut out = Vec::new();
        self.read.set(0);
        loop {
            if self.cancel.is_cancelled() {
                self.interrupted.set(true);
                return Err(de::Error::custom("interrupted"));
            }
            match seq.next_element::<Vec<f64>>()? {
                Some(row) => out.push(row),
                None => return Ok(out),
            }
            self.read.set(out.len());
        }
    }
}

/// Give every parameter missing from the checkpoint's config (one added to the
/// table since it was written) the value of the checkpoint's preset. Anything
/// else wrong with the config (an unknown preset or parameter, a bad value) is
/// left for deserialising and checking to report.
fn complete_config(doc: &mut Value) {
    let Some(config) = doc.get_mut("config").and_then(Value::as_object_mut) else {
        return;
    };
    let Some(defaults) = config
        .get("preset")
        .and_then(Value::as_str)
        .and_then(|name| preset::config(name).ok())
    else {
        return;
    };
    for (name, value) in defaults.to_json_map() {
        config.entry(name).or_insert(value);
    }
}

/// `treeik-checkpoint-1` to the current format: the `fast` field (the fast
/// preset's state, or null) becomes the strategy's state; the scenario
/// fingerprint is checked the old way and recomputed; the preset and selection
/// names are replaced when the config is checked (`seed` is an alias).
fn migrate_1(doc: &mut Value) -> std::result::Result<(), String> {
    let obj = doc
        .as_object_mut()
        .ok_or("not a valid checkpoint: not a JSON object")?;
    let text = obj
        .get("scenario_text")
        .and_then(Value::as_str)
        .unwrap_or("");
    let walls = obj
        .get("config")
        .and_then(|c| c.get("walls"))
        .and_then(Value::as_bool)
        .unwrap_or(true);
    let old = obj.get("scenario_fingerprint").and_then(Value::as_str);
    if old != Some(legacy_fingerprint(text, walls).as_str()) {
        return Err(format!(
            "its scenario fingerprint does not match its scenario ({})",
            MIGRATED_FORMATS[0]
        ));
    }
    let new = content_fingerprint(text, walls);
    obj.insert("scenario_fingerprint".into(), Value::from(new));
    let fast = obj.remove("fast").unwrap_or(Value::Null);
    let (strategy, state) = if fast.is_null() {
        ("report", Value::Object(Default::default()))
    } else {
        ("fast", fast)
    };
    obj.insert("format".into(), Value::from(CHECKPOINT_FORMAT));
    obj.insert("strategy".into(), Value::from(strategy));
    obj.insert("state".into(), state);
    Ok(())
}
