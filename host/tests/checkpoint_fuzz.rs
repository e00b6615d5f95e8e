//! Property tests for checkpoints (issue 28): a damaged, truncated, extended or crafted
//! checkpoint is refused with one line, never a panic and never a silent wrong resume.
//!
//! The input is a real checkpoint: a 27-sphere deposition (walls, friction, neighbour
//! lists with contact history) run for 200 steps on the CPU.
//! - Byte mutations (bit flips, truncation, appended bytes, overwritten ranges):
//!   [`Checkpoint::from_bytes`] returns an error or (a mutation that changes nothing) the
//!   same checkpoint.
//! - Crafted files (a decoded checkpoint with a count, index, id, type tag, length or
//!   header field changed, written with a valid checksum): reading and resuming and
//!   stepping either fails with an error or runs; neither panics.
//!
//! `PROPTEST_CASES=5000 cargo test --release -p blaze-host --test checkpoint_fuzz` runs more.

use blaze_host::checkpoint::{Checkpoint, ReadError};
use blaze_host::scene::Scene;
use blaze_host::{Backend, DeviceChoice, Simulation, World, WorldOptions};
use proptest::prelude::*;
use proptest::test_runner::Config;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::OnceLock;

fn scene() -> &'static Scene {
    static S: OnceLock<Scene> = OnceLock::new();
    S.get_or_init(|| {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/box_deposition_quick.json");
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        v["fill"][0]["count"] = 27.into();
        v["fill"][0]["spacing"] = 0.0085.into();
        Scene::from_json_str(&v.to_string()).unwrap()
    })
}

/// The checkpoint and its bytes.
fn real() -> &'static (Checkpoint, Vec<u8>) {
    static C: OnceLock<(Checkpoint, Vec<u8>)> = OnceLock::new();
    C.get_or_init(|| {
        let world = World::from_scene(scene(), &WorldOptions::default()).unwrap();
        let mut sim = Simulation::new(world, Backend::open(DeviceChoice::Cpu).unwrap()).unwrap();
        sim.run_steps(200).unwrap();
        let ck = sim.checkpoint(scene(), false, 400).unwrap();
        let bytes = ck.to_bytes().unwrap();
        let ck = Checkpoint::from_bytes(&bytes).unwrap();
        assert!(ck.state.count.iter().any(|&c| c > 0), "the test checkpoint must hold neighbour lists");
        (ck, bytes)
    })
}

#[derive(Clone, Debug)]
enum Damage {
    Flip(usize, u8),
    Truncate(usize),
    Append(Vec<u8>),
    Overwrite(usize, Vec<u8>),
}

fn damage() -> impl Strategy<Value = Damage> {
    let at = any::<prop::sample::Index>();
    prop_oneof![
        (at.clone(), 0u8..8).prop_map(|(i, b)| Damage::Flip(i.index(usize::MAX), b)),
        at.clone().prop_map(|i| Damage::Truncate(i.index(usize::MAX))),
        prop::collection::vec(any::<u8>(), 1..64).prop_map(Damage::Append),
        (at, prop::collection::vec(any::<u8>(), 1..32)).prop_map(|(i, b)| Damage::Overwrite(i.index(usize::MAX), b)),
    ]
}

fn apply(bytes: &[u8], d: &Damage) -> Vec<u8> {
    let mut b = bytes.to_vec();
    match d {
        Damage::Flip(i, bit) => b[i % bytes.len()] ^= 1 << bit,
        Damage::Truncate(i) => b.truncate(i % bytes.len()),
        Damage::Append(tail) => b.extend_from_slice(tail),
        Damage::Overwrite(i, with) => {
            let at = i % bytes.len();
            let end = (at + with.len()).min(b.len());
            b[at..end].copy_from_slice(&with[..end - at]);
        }
    }
    b
}

/// A field of a decoded checkpoint changed, the file then written with a valid checksum.
#[derive(Clone, Debug)]
enum Craft {
    Count(usize, u32),
    Neighbour(usize, u32),
    Id(usize, u32),
    TypeTag(usize, u32),
    HistoryId(usize, u32),
    Lane(usize, usize, f32),
    Shorten(usize),
    Header(usize, u64),
}

fn craft() -> impl Strategy<Value = Craft> {
    let at = || any::<prop::sample::Index>().prop_map(|i| i.index(usize::MAX));
    let value = || prop_oneof![0u32..40, Just(u32::MAX), any::<u32>(), Just(1 << 28)];
    prop_oneof![
        (at(), value()).prop_map(|(i, v)| Craft::Count(i, v)),
        (at(), value()).prop_map(|(i, v)| Craft::Neighbour(i, v)),
        (at(), value()).prop_map(|(i, v)| Craft::Id(i, v)),
        (at(), value()).prop_map(|(i, v)| Craft::TypeTag(i, v)),
        (at(), value()).prop_map(|(i, v)| Craft::HistoryId(i, v)),
        (at(), at(), prop_oneof![Just(f32::NAN), Just(f32::INFINITY), Just(-1.0f32), Just(0.0), Just(1e30)])
            .prop_map(|(a, i, x)| Craft::Lane(a, i, x)),
        at().prop_map(Craft::Shorten),
        (0usize..8, prop_oneof![0u64..64, Just(u64::MAX), Just(1_000_000_000_000_000), Just(1 << 28)])
            .prop_map(|(f, v)| Craft::Header(f, v)),
    ]
}

fn edit(ck: &mut Checkpoint, c: &Craft) {
    let s = &mut ck.state;
    let pick = |len: usize, i: usize| if len == 0 { None } else { Some(i % len) };
    match *c {
        Craft::Count(i, v) => pick(s.count.len(), i).into_iter().for_each(|i| s.count[i] = v),
        Craft::Neighbour(i, v) => pick(s.nbr.len(), i).into_iter().for_each(|i| s.nbr[i] = v),
        Craft::Id(i, v) => pick(s.id.len(), i).into_iter().for_each(|i| s.id[i] = v),
        Craft::TypeTag(i, v) => {
            pick(s.vec4[1].len(), i).into_iter().for_each(|i| s.vec4[1][i][3] = blaze_kernels::math::tag(v))
        }
        Craft::HistoryId(i, v) => pick(s.hist_id.len(), i).into_iter().for_each(|i| s.hist_id[i] = v),
        Craft::Lane(a, i, x) => {
            let a = a % s.vec4.len();
            pick(s.vec4[a].len(), i).into_iter().for_each(|i| s.vec4[a][i][i % 4] = x as _);
        }
        Craft::Shorten(a) => match a % 4 {
            0 => _ = s.id.pop(),
            1 => _ = s.count.pop(),
            2 => _ = s.nbr.pop(),
            _ => _ = s.vec4[a % 10].pop(),
        },
        Craft::Header(f, v) => {
            let h = &mut ck.header;
            let mut p: serde_json::Value = serde_json::to_value(h.params).unwrap();
            let key = ["n", "slots", "n_cells", "n_planes", "flags", "grid_dims"][f % 6];
            match f {
                6 => h.step = v,
                7 => h.next_id = v as u32,
                _ if key == "grid_dims" => p[key][0] = v.min(u32::MAX as u64).into(),
                _ => p[key] = v.min(u32::MAX as u64).into(),
            }
            h.params = serde_json::from_value(p).unwrap();
        }
    }
}

fn config() -> Config {
    // 256 cases unless PROPTEST_CASES says otherwise.
    Config { failure_persistence: None, ..Config::default() }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn damaged_bytes_are_refused_or_unchanged(d in damage()) {
        let (ck, bytes) = real();
        let b = apply(bytes, &d);
        match catch_unwind(|| Checkpoint::from_bytes(&b)) {
            Err(_) => return Err(TestCaseError::fail(format!("panicked on {d:?}"))),
            Ok(Ok(read)) => prop_assert!(&read == ck, "{d:?} was read as a different checkpoint"),
            Ok(Err(ReadError::Damaged(what) | ReadError::Refused(what))) => {
                prop_assert!(!what.is_empty() && !what.contains('\n'), "{what:?}");
                prop_assert!(b != *bytes, "the real checkpoint was refused: {what}");
            }
        }
    }

    #[test]
    fn crafted_checkpoints_error_or_resume(c in craft()) {
        let (ck, _) = real();
        let mut ck = ck.clone();
        edit(&mut ck, &c);
        let bytes = ck.to_bytes().unwrap();
        let run = catch_unwind(AssertUnwindSafe(|| -> Result<(), String> {
            let read = Checkpoint::from_bytes(&bytes).map_err(|e| format!("{e:?}"))?;
            let mut sim = Simulation::resume(&read, Backend::open(DeviceChoice::Cpu).unwrap()).map_err(|e| e.to_string())?;
            sim.run_steps(20).map_err(|e| e.to_string())?;
            Ok(())
        }));
        prop_assert!(run.is_ok(), "panicked on {c:?}");
    }
}

/// The checks the crafted cases rely on, each named: a file with a valid checksum but an
/// out-of-range index, count, id or step is refused as damaged, with what is wrong.
#[test]
fn crafted_checkpoints_name_what_is_wrong() {
    let (ck, _) = real();
    let mut sim = Simulation::resume(ck, Backend::open(DeviceChoice::Cpu).unwrap()).unwrap();
    sim.run_steps(20).unwrap();
    let refused = |c: Craft, expect: &str| {
        let mut ck = ck.clone();
        edit(&mut ck, &c);
        match Checkpoint::from_bytes(&ck.to_bytes().unwrap()) {
            Err(ReadError::Damaged(what)) => assert!(what.contains(expect), "{c:?}: {what}"),
            other => panic!("{c:?} was not refused: {other:?}"),
        }
    };
    let first_listed =
        ck.state.count.iter().position(|&c| c > 0).unwrap() * ck.header.params.to_params((0, 0)).slots as usize;
    refused(Craft::Neighbour(first_listed, 1 << 28), "lists neighbour 268435456");
    refused(Craft::Count(0, 1 << 28), "neighbours in");
    refused(Craft::Id(0, ck.state.id[1]), "appears twice");
    refused(Craft::Header(6, 1_000_000_000_000_000), "beyond the run's 400 steps");
    refused(Craft::Header(2, 7), "cells with 7 in all");
    refused(Craft::Shorten(1), "count holds");
    refused(Craft::Lane(0, 0, f32::NAN), "not finite");
    let mut bad = ck.clone();
    bad.state.hist_xi[0][1] = f32::NAN as _;
    assert!(
        matches!(Checkpoint::from_bytes(&bad.to_bytes().unwrap()), Err(ReadError::Damaged(w)) if w == "contact spring 0 is not finite")
    );
    // Type tags are the scene's business: refused at resume, with the particle named.
    let mut bad = ck.clone();
    edit(&mut bad, &Craft::TypeTag(3, 1 << 28));
    let read = Checkpoint::from_bytes(&bad.to_bytes().unwrap()).unwrap();
    let err = Simulation::resume(&read, Backend::open(DeviceChoice::Cpu).unwrap())
        .err()
        .expect("a type tag past the scene's types is refused")
        .to_string();
    assert!(err.contains("particle 3 has type 268435456"), "{err}");
}

#[test]
fn appended_bytes_and_an_edited_scene_are_refused() {
    let (ck, bytes) = real();
    let mut longer = bytes.clone();
    longer.extend_from_slice(b"garbage");
    assert!(matches!(Checkpoint::from_bytes(&longer), Err(ReadError::Damaged(w)) if w.contains("checksum")));
    // A scene edited after the checkpoint was made, in a file whose checksum is good.
    let mut edited = ck.clone();
    edited.header.scene = edited.header.scene.replacen("0.6", "0.7", 1);
    assert_ne!(edited.header.scene, ck.header.scene);
    assert!(
        matches!(Checkpoint::from_bytes(&edited.to_bytes().unwrap()), Err(ReadError::Damaged(w)) if w.contains("scene was edited"))
    );
}
