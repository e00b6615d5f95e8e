//! Every field the scene parser accepts is documented in docs/SCENES.md.
//!
//! The parser rejects unknown fields and names the ones it expects, so the accepted
//! fields are read from the parser itself: every JSON object of every shipped scene (and
//! of docs/SCENES.md's own examples) gets an unknown field, and the names in the error
//! must each appear in the reference as a code span or a quoted key.

use std::collections::BTreeSet;
use std::path::Path;

use blaze_host::scene::Scene;
use serde_json::Value;

/// JSON pointers of every object inside `v`.
fn objects(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            out.push(at.clone());
            for (k, x) in m {
                objects(x, format!("{at}/{k}"), out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                objects(x, format!("{at}/{i}"), out);
            }
        }
        _ => {}
    }
}

/// The field names listed by an "unknown field ..., expected one of `a`, `b`" error.
fn expected_fields(msg: &str) -> Vec<String> {
    let Some(i) = msg.find("expected") else {
        return Vec::new();
    };
    msg[i..].split('`').skip(1).step_by(2).map(str::to_string).collect()
}

#[test]
fn every_accepted_scene_field_is_documented() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let doc = std::fs::read_to_string(root.join("docs/SCENES.md")).unwrap();
    let mut scenes: Vec<(String, Value)> = Vec::new();
    for entry in std::fs::read_dir(root.join("scenes")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "json") {
            scenes
                .push((p.display().to_string(), serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()));
        }
    }
    // The reference's own examples (```json blocks that parse as a whole scene).
    for (i, block) in doc.split("```json").skip(1).enumerate() {
        let body = block.split("```").next().unwrap_or("");
        if let Ok(v) = serde_json::from_str::<Value>(body) {
            if v.get("particle_types").is_some() {
                scenes.push((format!("docs/SCENES.md example {i}"), v));
            }
        }
    }
    assert!(scenes.len() >= 15, "found {} scenes", scenes.len());
    let mut accepted = BTreeSet::new();
    let mut probed = 0;
    for (name, v) in &scenes {
        let mut at = Vec::new();
        objects(v, String::new(), &mut at);
        for ptr in at {
            let mut w = v.clone();
            match w.pointer_mut(&ptr) {
                Some(Value::Object(m)) => m.insert("zz_not_a_field".into(), Value::from(1)),
                _ => continue,
            };
            let Err(e) = Scene::from_json_str(&w.to_string()) else {
                continue;
            };
            let msg = e.to_string();
            if msg.contains("zz_not_a_field") {
                probed += 1;
                let fields = expected_fields(&msg);
                assert!(!fields.is_empty(), "{name}{ptr}: the error names no expected fields: {msg}");
                accepted.extend(fields);
            }
        }
    }
    assert!(probed >= 20 && accepted.len() >= 40, "probed {probed} objects, {} fields", accepted.len());
    // As a code span of its own, a dotted path's last part (`particles[i].position`) or
    // a quoted key in an example.
    let documented =
        |f: &str| [format!("`{f}`"), format!(".{f}`"), format!("\"{f}\"")].iter().any(|s| doc.contains(s.as_str()));
    let missing: Vec<_> = accepted.iter().filter(|f| !documented(f)).collect();
    assert!(missing.is_empty(), "accepted by the parser but not documented in docs/SCENES.md: {missing:?}");
}
