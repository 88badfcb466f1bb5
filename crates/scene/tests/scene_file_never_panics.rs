//! Scene files fed arbitrary bytes and mutated valid scenes: `parse` may not panic, and
//! answers with a scene or an error that says something (issue 10). The bounded, every-run
//! companion of the `scene_toml` cargo-fuzz target, mutating that target's seeds.

use scene::DEFAULT_WHITE_CD_M2;
use std::path::Path;

use proptest::prelude::*;

/// Cases per property: a few seconds of parsing and texture building.
const CASES: u32 = 256;
/// Longest arbitrary input.
const MAX_ARBITRARY_BYTES: usize = 512;
/// Most edits applied to one valid scene.
const MAX_EDITS: usize = 8;

macro_rules! seed {
    ($file:literal) => {
        include_bytes!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../fuzz/seeds/scene_toml/",
            $file
        ))
        .as_slice()
    };
}

const SEEDS: [&[u8]; 5] = [
    seed!("minimal.toml"),
    seed!("checker_noise_plane.toml"),
    seed!("small_chart.toml"),
    seed!("occluding-bar.toml"),
    seed!("night_lamps.toml"),
];

/// Image textures are looked up here, a folder that does not exist, so no case reads a file.
const NO_SUCH_BASE: &str = "/nonexistent-vsi-proptest-base";

fn parse(bytes: &[u8]) -> Result<scene::Scene, scene::SceneError> {
    // Invalid UTF-8 replaced, so that the bytes still reach the parser.
    let text = String::from_utf8_lossy(bytes);
    scene::parse(
        &text,
        "p.toml",
        "p",
        Path::new(NO_SUCH_BASE),
        DEFAULT_WHITE_CD_M2,
    )
}

/// One change to a valid file; positions wrap around its length.
#[derive(Debug, Clone)]
enum Edit {
    Flip(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1..=u8::MAX).prop_map(|(at, mask)| Edit::Flip(at, mask)),
        (any::<usize>(), any::<u8>()).prop_map(|(at, b)| Edit::Insert(at, b)),
        any::<usize>().prop_map(Edit::Delete),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn mutate(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut out = seed.to_vec();
    for e in edits {
        match *e {
            Edit::Flip(at, mask) if !out.is_empty() => {
                let i = at % out.len();
                out[i] ^= mask;
            }
            Edit::Insert(at, b) => {
                let i = at % (out.len() + 1);
                out.insert(i, b);
            }
            Edit::Delete(at) if !out.is_empty() => {
                let i = at % out.len();
                out.remove(i);
            }
            Edit::Truncate(at) => out.truncate(at % (out.len() + 1)),
            _ => {}
        }
    }
    out
}

#[test]
fn every_seed_is_a_valid_scene() {
    for s in SEEDS {
        parse(s).unwrap();
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, ..ProptestConfig::default() })]

    #[test]
    fn scene_toml_never_panics(
        arbitrary in prop::collection::vec(any::<u8>(), 0..MAX_ARBITRARY_BYTES),
        k in 0..SEEDS.len(),
        edits in prop::collection::vec(edit(), 1..=MAX_EDITS),
    ) {
        for bytes in [arbitrary, mutate(SEEDS[k], &edits)] {
            if let Err(e) = parse(&bytes) {
                prop_assert!(!e.message.trim().is_empty(), "an error with no message: {e}");
                prop_assert!(!e.field.is_empty(), "an error that names no field: {e}");
            }
        }
    }
}
