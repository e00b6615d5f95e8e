//! Property tests for the scene loader (issue 8, "input that cannot break it").
//!
//! Inputs: arbitrary JSON documents (nested objects and arrays, strings, bools, nulls and
//! numbers written as raw text: huge, tiny, out of range, `NaN`-like tokens), truncated or
//! garbled scene files, and mutations of the shipped scenes in `scenes/*.json` (a leaf
//! replaced by a random value, a key deleted, an unknown key added, a number's sign flipped
//! or its magnitude changed by 1e+-30 or by a factor 0.5 to 2 (which often keeps the scene
//! valid, so the particle checks run), a count set to 1e12 and other extremes, an array
//! entry duplicated; one to three of these per case).
//!
//! For every input, [`Scene::from_json_str`]:
//! - never panics (checked with `catch_unwind`);
//! - returns within [`TIME_LIMIT`] (so a count of 1e12 must be refused before the
//!   particles are generated);
//! - on `Err`, follows the message rule of [`check_message`]: the text is
//!   `PATH: REASON` with `PATH` the error's `field_path()`, a field path such as
//!   `fill[0].count` or `particle_types[1].radius`, or, for errors about the document as a
//!   whole (empty `field_path()`: not JSON, not an object, a missing top-level field,
//!   trailing characters), serde_json's message, which ends with the position
//!   ` at line L column C`; never empty and free of control characters (one line: user
//!   text such as an unknown key is shown escaped);
//! - on `Ok`, `validate()` passes again and, below [`BUILD_LIMIT`] particles,
//!   `build_particles()` returns exactly `particle_count()` particles; neither panics and
//!   each returns within [`TIME_LIMIT`].
//!
//! 256 cases per property by default; `PROPTEST_CASES=10000 cargo test --release -p
//! blaze-host --test scene_fuzz` runs more. Failing inputs are shrunk and printed (no
//! regression files are written). `SCENE_FUZZ_PRINT=1` prints every error message.

use blaze_host::scene::Scene;
use proptest::prelude::*;
use proptest::test_runner::Config;
use serde_json::Value;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Longest any one call may take.
const TIME_LIMIT: Duration = Duration::from_secs(2);
/// `build_particles()` is exercised on accepted scenes with fewer particles than this.
const BUILD_LIMIT: u64 = 100_000;

fn config() -> Config {
    Config { failure_persistence: None, ..Config::default() }
}

// ---------------------------------------------------------------------------------------
// the checks

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(non-string panic payload)".into())
}

fn excerpt(text: &str) -> String {
    if text.len() <= 2000 {
        return text.to_string();
    }
    let mut end = 2000;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}... ({} bytes)", &text[..end], text.len())
}

/// Runs `f` without letting a panic escape, and times it.
fn guarded<T>(what: &str, text: &str, f: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    let t = Instant::now();
    let r = catch_unwind(AssertUnwindSafe(f));
    let elapsed = t.elapsed();
    let v =
        r.map_err(|p| TestCaseError::fail(format!("{what} panicked: {}\ninput: {}", panic_text(&*p), excerpt(text))))?;
    if elapsed >= TIME_LIMIT {
        return Err(TestCaseError::fail(format!(
            "{what} took {elapsed:?} (limit {TIME_LIMIT:?})\ninput: {}",
            excerpt(text)
        )));
    }
    Ok(v)
}

/// A field path: `segment(.segment)*`, each segment an identifier (`[a-z_][a-z0-9_]*`)
/// followed by zero or more indices `[N]`.
fn is_field_path(path: &str) -> bool {
    !path.is_empty()
        && path.split('.').all(|seg| {
            let name_end = seg.find('[').unwrap_or(seg.len());
            let (name, mut rest) = seg.split_at(name_end);
            let mut chars = name.chars();
            let ok_name = chars.next().is_some_and(|c| c.is_ascii_lowercase() || c == '_')
                && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
            if !ok_name {
                return false;
            }
            while !rest.is_empty() {
                let Some(close) = rest.find(']') else {
                    return false;
                };
                let digits = &rest[1..close];
                if !rest.starts_with('[') || digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) {
                    return false;
                }
                rest = &rest[close + 1..];
            }
            true
        })
}

/// Ends with serde_json's ` at line L column C`.
fn ends_with_position(msg: &str) -> bool {
    let Some(i) = msg.rfind(" at line ") else {
        return false;
    };
    let rest = &msg[i + " at line ".len()..];
    let Some((line, col)) = rest.split_once(" column ") else {
        return false;
    };
    !line.is_empty()
        && !col.is_empty()
        && line.chars().all(|c| c.is_ascii_digit())
        && col.chars().all(|c| c.is_ascii_digit())
}

/// The message rule (see the module docs): `field_path(): reason` for a field, serde_json's
/// positioned message for the document as a whole; never empty, no control characters
/// (so always one line).
fn check_message(e: &blaze_host::scene::SceneError, text: &str) -> Result<(), TestCaseError> {
    let msg = e.to_string();
    let path = e.field_path();
    if std::env::var_os("SCENE_FUZZ_PRINT").is_some() {
        eprintln!("ERR {msg}");
    }
    let fail = |why: &str| {
        Err(TestCaseError::fail(format!(
            "error message {why}: {msg:?} (field_path {path:?})\ninput: {}",
            excerpt(text)
        )))
    };
    if msg.trim().is_empty() || msg.chars().any(char::is_control) {
        return fail("is empty or has a control character (a line break, say)");
    }
    if path.is_empty() {
        if !ends_with_position(&msg) {
            return fail("has no field path and no position in the text");
        }
    } else {
        if !is_field_path(path) {
            return fail("has a malformed field path");
        }
        match msg.strip_prefix(path).and_then(|r| r.strip_prefix(": ")) {
            Some(reason) if !reason.trim().is_empty() => {}
            _ => return fail("does not read `field.path: reason`"),
        }
    }
    Ok(())
}

/// Everything one input must satisfy.
fn check_input(text: &str) -> Result<(), TestCaseError> {
    match guarded("Scene::from_json_str", text, || Scene::from_json_str(text))? {
        Err(e) => check_message(&e, text),
        Ok(scene) => {
            let v = guarded("Scene::validate", text, || scene.validate())?;
            prop_assert!(v.is_ok(), "accepted scene fails validate(): {:?}", v);
            let n = scene.particle_count();
            // An empty start is valid only with sources to fill it.
            prop_assert!(n > 0 || !scene.sources.is_empty());
            if n < BUILD_LIMIT {
                let ps = guarded("Scene::build_particles", text, || scene.build_particles())?;
                match ps {
                    Ok(ps) => prop_assert_eq!(ps.len() as u64, n),
                    Err(e) => prop_assert!(false, "accepted scene fails build_particles(): {}", e),
                }
            }
            Ok(())
        }
    }
}

// ---------------------------------------------------------------------------------------
// inputs

/// The shipped scenes: (file name, text, parsed value).
fn shipped() -> &'static [(String, String, Value)] {
    static SCENES: OnceLock<Vec<(String, String, Value)>> = OnceLock::new();
    SCENES.get_or_init(|| {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
        let mut paths: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        paths.sort();
        let scenes: Vec<_> = paths
            .iter()
            .map(|p| {
                let text = std::fs::read_to_string(p).unwrap();
                let value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                (p.file_name().unwrap().to_string_lossy().into_owned(), text, value)
            })
            .collect();
        assert!(scenes.len() >= 4, "expected the shipped scenes in {}", dir.display());
        scenes
    })
}

/// Words of the scene format, so that generated objects often hit real fields and values.
const WORDS: &[&str] = &[
    "name",
    "description",
    "gravity",
    "dt",
    "duration",
    "output_interval",
    "integrator",
    "neighbor_skin",
    "materials",
    "density",
    "particle_types",
    "shape",
    "radius",
    "material",
    "interactions",
    "stiffness",
    "contact_time",
    "restitution",
    "friction",
    "tangential_stiffness_ratio",
    "tangential_damping_ratio",
    "walls",
    "kind",
    "point",
    "normal",
    "min",
    "max",
    "fill",
    "particle_type",
    "count",
    "spacing",
    "jitter",
    "seed",
    "velocity",
    "particles",
    "position",
    "angular_velocity",
    "plane",
    "box",
    "lattice",
    "random",
    "explicit",
    "sources",
    "rate",
    "t_start",
    "t_end",
    "sphere",
    "forward_euler",
    "symplectic_euler",
    "velocity_verlet",
    "bead",
    "bead8",
    "bead16",
    "steel_wall",
    "wall",
    "objects",
    "cylinder",
    "prism",
    "vertices",
    "extrude",
    "centre",
    "size",
    "axes",
    "attach_to",
    "object0",
    "",
];

/// Numbers as raw JSON text, including ones a `serde_json::Value` cannot hold and tokens
/// that are not JSON at all.
fn number_text() -> impl Strategy<Value = String> {
    const SPECIAL: &[&str] = &[
        "0",
        "-0",
        "0.0",
        "-0.0",
        "1",
        "-1",
        "2",
        "0.5",
        "1e308",
        "-1e308",
        "1.7976931348623157e308",
        "1e309",
        "-1e400",
        "1e-400",
        "5e-324",
        "-5e-324",
        "2.2250738585072014e-308",
        "1e-30",
        "1e30",
        "-1e30",
        "1e-45",
        "3.4028235e38",
        "3.5e38",
        "1e12",
        "1000000000000",
        "200000001",
        "18446744073709551615",
        "18446744073709551616",
        "-9223372036854775808",
        "9007199254740993",
        "123456789012345678901234567890",
        "0.004",
        "0.0001",
        "1600",
        "NaN",
        "-NaN",
        "Infinity",
        "-Infinity",
        "nan",
        "inf",
        "1e",
        "--1",
        "0x10",
        "01",
        ".5",
    ];
    prop_oneof![
        4 => prop::sample::select(SPECIAL).prop_map(str::to_string),
        2 => (-1000i64..=1000).prop_map(|i| i.to_string()),
        2 => any::<f64>()
            .prop_filter("finite", |x| x.is_finite())
            .prop_map(|x| format!("{x:e}")),
        1 => (-40i32..=40, -9.99f64..9.99).prop_map(|(e, m)| format!("{m}e{e}")),
    ]
}

fn string_text() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => prop::sample::select(WORDS).prop_map(|s| s.to_string()),
        1 => "\\PC{0,12}",
        1 => "[ -~]{0,40}",
    ]
    .prop_map(|s| serde_json::to_string(&s).unwrap())
}

fn leaf_text() -> impl Strategy<Value = String> {
    prop_oneof![
        1 => Just("null".to_string()),
        1 => any::<bool>().prop_map(|b| b.to_string()),
        4 => number_text(),
        3 => string_text(),
    ]
}

/// An arbitrary JSON value as text (objects may repeat keys, numbers may be out of range).
fn json_text() -> impl Strategy<Value = String> {
    leaf_text().prop_recursive(5, 64, 8, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..8).prop_map(|v| format!("[{}]", v.join(","))),
            prop::collection::vec((string_text(), inner), 0..8).prop_map(|kv| {
                let body: Vec<String> = kv.iter().map(|(k, v)| format!("{k}:{v}")).collect();
                format!("{{{}}}", body.join(","))
            }),
        ]
    })
}

/// A scene-shaped object: each top-level field present or not, each with an arbitrary value.
fn scene_shaped_text() -> impl Strategy<Value = String> {
    const TOP: &[&str] = &[
        "name",
        "description",
        "gravity",
        "dt",
        "duration",
        "output_interval",
        "integrator",
        "neighbor_skin",
        "materials",
        "particle_types",
        "interactions",
        "walls",
        "fill",
    ];
    prop::collection::vec((any::<bool>(), json_text()), TOP.len()).prop_map(|fields| {
        let body: Vec<String> = TOP
            .iter()
            .zip(fields)
            .filter(|(_, (present, _))| *present)
            .map(|(k, (_, v))| format!("\"{k}\":{v}"))
            .collect();
        format!("{{{}}}", body.join(","))
    })
}

/// One edit of a parsed scene. Selectors pick a node by index modulo the number of
/// candidates; `Raw` values are spliced in as text after serialisation.
#[derive(Debug, Clone)]
enum Mutation {
    ReplaceLeaf(usize, String),
    DeleteKey(usize),
    AddUnknownKey(usize, String, String),
    ScaleNumber(usize, f64),
    NudgeNumber(usize, f64),
    SetCount(usize, String),
    DuplicateEntry(usize),
    ReplaceAny(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let sel = any::<usize>();
    prop_oneof![
        4 => (sel, leaf_text()).prop_map(|(s, v)| Mutation::ReplaceLeaf(s, v)),
        2 => sel.prop_map(Mutation::DeleteKey),
        2 => (sel, "[a-z_]{1,12}", leaf_text())
            .prop_map(|(s, k, v)| Mutation::AddUnknownKey(s, k, v)),
        3 => (sel, prop::sample::select(&[-1.0, 1e30, 1e-30, -1e30, -1e-30][..]))
            .prop_map(|(s, f)| Mutation::ScaleNumber(s, f)),
        4 => (sel, 0.5f64..2.0).prop_map(|(s, f)| Mutation::NudgeNumber(s, f)),
        2 => (sel, prop::sample::select(&[
                "1000000000000", "1e12", "0", "-1", "1", "2", "18446744073709551615",
                "200000001", "300000000", "1.5", "\"many\"", "null",
            ][..]))
            .prop_map(|(s, v)| Mutation::SetCount(s, v.to_string())),
        2 => sel.prop_map(Mutation::DuplicateEntry),
        1 => (sel, json_text()).prop_map(|(s, v)| Mutation::ReplaceAny(s, v)),
    ]
}

/// JSON pointers of the nodes of `v` that satisfy `want`, in document order.
fn pointers(v: &Value, want: &dyn Fn(&Value, Option<&str>) -> bool) -> Vec<String> {
    fn walk(
        v: &Value,
        key: Option<&str>,
        at: String,
        want: &dyn Fn(&Value, Option<&str>) -> bool,
        out: &mut Vec<String>,
    ) {
        if want(v, key) {
            out.push(at.clone());
        }
        match v {
            Value::Object(m) => {
                for (k, c) in m {
                    let esc = k.replace('~', "~0").replace('/', "~1");
                    walk(c, Some(k), format!("{at}/{esc}"), want, out);
                }
            }
            Value::Array(a) => {
                for (i, c) in a.iter().enumerate() {
                    walk(c, None, format!("{at}/{i}"), want, out);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(v, None, String::new(), want, &mut out);
    out
}

/// Splits a JSON pointer into (parent pointer, last token unescaped).
fn parent_of(ptr: &str) -> Option<(&str, String)> {
    let i = ptr.rfind('/')?;
    Some((&ptr[..i], ptr[i + 1..].replace("~1", "/").replace("~0", "~")))
}

/// Applies the mutations; raw-text values are kept in `raws` and spliced in by `render`.
fn mutate(mut v: Value, muts: &[Mutation], raws: &mut Vec<String>) -> Value {
    let raw = |text: String, raws: &mut Vec<String>| {
        raws.push(text);
        Value::String(format!("\u{1}RAW{}\u{1}", raws.len() - 1))
    };
    for m in muts {
        match m {
            Mutation::ReplaceLeaf(s, text) => {
                let ps = pointers(&v, &|n, _| !n.is_object() && !n.is_array());
                if !ps.is_empty() {
                    let val = raw(text.clone(), raws);
                    *v.pointer_mut(&ps[s % ps.len()]).unwrap() = val;
                }
            }
            Mutation::ReplaceAny(s, text) => {
                let ps = pointers(&v, &|_, _| true);
                let val = raw(text.clone(), raws);
                let p = &ps[s % ps.len()];
                if p.is_empty() {
                    v = val;
                } else {
                    *v.pointer_mut(p).unwrap() = val;
                }
            }
            Mutation::DeleteKey(s) => {
                let ps = pointers(&v, &|_, k| k.is_some());
                if !ps.is_empty() {
                    let (parent, key) = parent_of(&ps[s % ps.len()]).unwrap();
                    let parent = parent.to_string();
                    if let Some(Value::Object(m)) = v.pointer_mut(&parent) {
                        m.remove(&key);
                    }
                }
            }
            Mutation::AddUnknownKey(s, key, text) => {
                let ps = pointers(&v, &|n, _| n.is_object());
                if !ps.is_empty() {
                    let val = raw(text.clone(), raws);
                    let p = ps[s % ps.len()].clone();
                    let target = if p.is_empty() { Some(&mut v) } else { v.pointer_mut(&p) };
                    if let Some(Value::Object(m)) = target {
                        m.insert(format!("x_{key}"), val);
                    }
                }
            }
            Mutation::ScaleNumber(s, f) | Mutation::NudgeNumber(s, f) => {
                let ps = pointers(&v, &|n, _| n.is_number());
                if !ps.is_empty() {
                    let p = ps[s % ps.len()].clone();
                    let x = v.pointer(&p).and_then(Value::as_f64).unwrap_or(0.0);
                    let val = raw(format!("{:e}", x * f), raws);
                    *v.pointer_mut(&p).unwrap() = val;
                }
            }
            Mutation::SetCount(s, text) => {
                let ps = pointers(&v, &|_, k| k == Some("count"));
                let val = raw(text.clone(), raws);
                if ps.is_empty() {
                    // explicit-only scenes: give a fill a count it does not allow
                    if let Some(Value::Object(f)) = v.pointer_mut("/fill/0") {
                        f.insert("count".into(), val);
                    }
                } else {
                    *v.pointer_mut(&ps[s % ps.len()]).unwrap() = val;
                }
            }
            Mutation::DuplicateEntry(s) => {
                let ps = pointers(&v, &|n, _| n.as_array().is_some_and(|a| !a.is_empty()));
                if !ps.is_empty() {
                    let p = ps[s % ps.len()].clone();
                    if let Some(Value::Array(a)) = v.pointer_mut(&p) {
                        let i = s / ps.len() % a.len();
                        let e = a[i].clone();
                        a.insert(i, e);
                    }
                }
            }
        }
    }
    v
}

/// Serialises `v` and splices the raw texts in.
fn render(v: &Value, raws: &[String]) -> String {
    let mut text = serde_json::to_string(v).unwrap();
    // later placeholders first: a raw text may itself contain an earlier placeholder's
    // characters only if it was generated with them, which the generators never do
    for (i, r) in raws.iter().enumerate().rev() {
        text = text.replace(&format!("\"\\u0001RAW{i}\\u0001\""), r);
    }
    text
}

fn mutated_scene() -> impl Strategy<Value = (usize, Vec<Mutation>)> {
    (any::<usize>(), prop::collection::vec(mutation(), 1..=3))
}

// ---------------------------------------------------------------------------------------
// the properties

proptest! {
    #![proptest_config(config())]

    #[test]
    fn arbitrary_json_never_breaks_the_loader(text in json_text()) {
        check_input(&text)?;
    }

    #[test]
    fn scene_shaped_json_never_breaks_the_loader(text in scene_shaped_text()) {
        check_input(&text)?;
    }

    #[test]
    fn mutated_shipped_scenes_never_break_the_loader((which, muts) in mutated_scene()) {
        let scenes = shipped();
        let (_, _, value) = &scenes[which % scenes.len()];
        let mut raws = Vec::new();
        let v = mutate(value.clone(), &muts, &mut raws);
        check_input(&render(&v, &raws))?;
    }

    #[test]
    fn truncated_or_garbled_scenes_never_break_the_loader(
        which in any::<usize>(),
        cut in any::<usize>(),
        insert in prop::option::of("[\\PC\\\\\"{}\\[\\],:]{1,3}"),
    ) {
        let scenes = shipped();
        let (_, text, _) = &scenes[which % scenes.len()];
        let mut at = cut % (text.len() + 1);
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        let input = match insert {
            Some(s) => format!("{}{s}{}", &text[..at], &text[at..]),
            None => text[..at].to_string(),
        };
        check_input(&input)?;
    }
}

// ---------------------------------------------------------------------------------------
// fixed cases: the generators' reason to exist, pinned

#[test]
fn shipped_scenes_pass_the_checks() {
    for (name, text, _) in shipped() {
        check_input(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(Scene::from_json_str(text).is_ok(), "{name}");
    }
}

#[test]
fn huge_count_is_refused_before_generating() {
    for (name, _, value) in shipped() {
        let mut v = value.clone();
        if let Some(Value::Object(f)) = v.pointer_mut("/fill/0") {
            if f.contains_key("count") {
                f.insert("count".into(), Value::from(1_000_000_000_000u64));
                let t = Instant::now();
                let e = Scene::from_json_str(&v.to_string()).unwrap_err().to_string();
                assert!(t.elapsed() < Duration::from_millis(100), "{name}: {:?}", t.elapsed());
                assert!(e.starts_with("fill[0].count: "), "{name}: {e}");
            }
        }
    }
}

#[test]
fn message_rule_examples() {
    assert!(is_field_path("fill[0].count"));
    assert!(is_field_path("fill[1].particles[0].position[2]"));
    assert!(is_field_path("particle_types[1].radius"));
    assert!(is_field_path("interactions"));
    assert!(!is_field_path(""));
    assert!(!is_field_path("fill[].count"));
    assert!(!is_field_path("fill[0]x"));
    assert!(!is_field_path("Fill"));
    assert!(ends_with_position("expected value at line 1 column 1"));
    assert!(!ends_with_position("expected value"));
    for text in ["", "{", "[]", "42", "{\"name\": 1}", "{} x"] {
        check_input(text).unwrap_or_else(|e| panic!("{text:?}: {e}"));
    }
}

#[test]
fn docs_example_scene_loads() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/SCENES.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let example = doc.split("## Example").nth(1).expect("an Example section");
    let json = example.split("```json").nth(1).and_then(|s| s.split("```").next()).unwrap();
    let scene = Scene::from_json_str(json).unwrap_or_else(|e| panic!("docs/SCENES.md example: {e}"));
    assert_eq!(scene.build_particles().unwrap().len(), 65);
}
