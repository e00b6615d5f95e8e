//! Messages for scene files that do not help a user in serde's words (issue 28): each
//! one line naming the field and what to write.

use blaze_host::scene::Scene;

fn quick() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/box_deposition_quick.json")).unwrap()
}

#[test]
fn an_empty_file_says_so() {
    for text in ["", " \n"] {
        let e = Scene::from_json_str(text).unwrap_err().to_string();
        assert!(e.starts_with("the scene is empty; write it as a JSON object"), "{e}");
    }
}

#[test]
fn a_byte_order_mark_is_accepted() {
    // Some Windows editors write one.
    assert!(Scene::from_json_str(&format!("\u{feff}{}", quick())).is_ok());
}

#[test]
fn a_count_written_as_a_float_says_to_write_an_integer() {
    let e = Scene::from_json_str(&quick().replace("\"count\": 512", "\"count\": 1e12")).unwrap_err().to_string();
    assert!(
        e.starts_with("fill[0].count: must be an integer: write 1000000000000 (digits only, no decimal point or exponent), got 1000000000000.0 at line"),
        "{e}"
    );
    let e = Scene::from_json_str(&quick().replace("\"count\": 512", "\"count\": 2.5")).unwrap_err().to_string();
    assert!(e.starts_with("fill[0].count: must be an integer, got 2.5 at line"), "{e}");
}
