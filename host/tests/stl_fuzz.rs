//! Property test for STL reading (issue 28): damaged or arbitrary bytes, binary or ASCII,
//! give a mesh or a one-line error naming the file; never a panic.

use blaze_host::objects::stl::read_stl;
use proptest::prelude::*;
use std::io::Cursor;
use std::path::Path;

/// A binary STL of a tetrahedron and its ASCII form.
fn meshes() -> [Vec<u8>; 2] {
    let (o, x, y, z) = ([0.0f32, 0.0, 0.0], [1.0f32, 0.0, 0.0], [0.0f32, 1.0, 0.0], [0.0f32, 0.0, 1.0]);
    let tris = [[o, y, x], [o, x, z], [o, z, y], [x, y, z]];
    let mut bin = vec![0u8; 80];
    bin.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    let mut ascii = String::from("solid t\n");
    for t in &tris {
        bin.extend_from_slice(&[0u8; 12]);
        ascii += "facet normal 0 0 0\nouter loop\n";
        for v in t {
            v.iter().for_each(|c| bin.extend_from_slice(&c.to_le_bytes()));
            ascii += &format!("vertex {} {} {}\n", v[0], v[1], v[2]);
        }
        bin.extend_from_slice(&[0u8; 2]);
        ascii += "endloop\nendfacet\n";
    }
    ascii += "endsolid t\n";
    [bin, ascii.into_bytes()]
}

fn check(bytes: &[u8]) -> Result<(), TestCaseError> {
    let path = Path::new("fuzzed.stl");
    match std::panic::catch_unwind(|| read_stl(&mut Cursor::new(bytes), path, 1e-3)) {
        Err(_) => Err(TestCaseError::fail("panicked")),
        Ok(Ok(tris)) => {
            prop_assert!(!tris.is_empty());
            Ok(())
        }
        Ok(Err(e)) => {
            let msg = e.to_string();
            prop_assert!(msg.contains("fuzzed.stl") && !msg.contains('\n'), "{msg:?}");
            Ok(())
        }
    }
}

#[test]
fn the_meshes_read() {
    for m in meshes() {
        assert_eq!(read_stl(&mut Cursor::new(&m), Path::new("t.stl"), 1.0).unwrap().len(), 4);
    }
}

proptest! {
    #![proptest_config(proptest::test_runner::Config { failure_persistence: None, ..Default::default() })]

    #[test]
    fn damaged_stl_never_panics(which in 0usize..2, at in any::<prop::sample::Index>(), with in prop::collection::vec(any::<u8>(), 0..40), cut in any::<prop::sample::Index>(), mode in 0u8..3) {
        let mut b = meshes()[which].clone();
        match mode {
            0 => {
                let i = at.index(b.len());
                let end = (i + with.len()).min(b.len());
                b[i..end].copy_from_slice(&with[..end - i]);
            }
            1 => b.truncate(cut.index(b.len())),
            _ => b.extend_from_slice(&with),
        }
        check(&b)?;
    }

    #[test]
    fn arbitrary_bytes_never_panic(b in prop::collection::vec(any::<u8>(), 0..400)) {
        check(&b)?;
    }
}
