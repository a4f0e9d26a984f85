//! "No input makes the program panic": the scene reader, the scene builder and a tiny render
//! under randomly damaged versions of the example scenes.
//!
//! Each case takes an example scene and breaks it: characters deleted, inserted or replaced,
//! or a value swapped for a hostile token (NaN, huge, negative, wrong type). Whatever comes
//! out must be a located error or a scene that builds and renders without panicking.

use proptest::prelude::*;
use std::path::Path;
use whitted::prelude::*;

const SCENES: [&str; 5] = [
    include_str!("../scenes/default.toml"),
    include_str!("../scenes/lecture.toml"),
    include_str!("../scenes/shapes.toml"),
    include_str!("../scenes/glass.toml"),
    include_str!("../scenes/mirrors.toml"),
];

/// Values that have broken parsers before: non-finite, extreme, negative, zero, wrong types.
const HOSTILE: [&str; 16] = [
    "nan",
    "inf",
    "-inf",
    "1e39",
    "-1",
    "0",
    "-0.0",
    "4294967296",
    "99999999999999999999",
    "\"x\"",
    "[]",
    "[1, 2]",
    "[nan, 0, 0]",
    "{}",
    "true",
    "[[0, 0, 0], [0, 0, 0], [0, 0, 0]]",
];

/// One way to damage a text.
#[derive(Clone, Debug)]
enum Damage {
    Delete {
        at: usize,
        len: usize,
    },
    Insert {
        at: usize,
        ch: char,
    },
    /// Replace the value after the `n`-th `=` with a hostile token.
    Value {
        n: usize,
        token: usize,
    },
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        (any::<usize>(), 1usize..12).prop_map(|(at, len)| Damage::Delete { at, len }),
        (
            any::<usize>(),
            prop::sample::select(vec!['[', ']', '{', '}', '"', '=', '\n', ',', '.', '#', 'é'])
        )
            .prop_map(|(at, ch)| Damage::Insert { at, ch }),
        (any::<usize>(), 0..HOSTILE.len()).prop_map(|(n, token)| Damage::Value { n, token }),
    ]
}

/// The byte index of the char boundary at or before `at % (len + 1)`.
fn boundary(text: &str, at: usize) -> usize {
    let mut i = at % (text.len() + 1);
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(text: &str, d: &Damage) -> String {
    let mut s = text.to_string();
    match *d {
        Damage::Delete { at, len } => {
            let a = boundary(&s, at);
            let b = boundary(&s, a + len.min(s.len() - a));
            s.replace_range(a..b.max(a), "");
        }
        Damage::Insert { at, ch } => {
            let a = boundary(&s, at);
            s.insert(a, ch);
        }
        Damage::Value { n, token } => {
            let equals: Vec<usize> = s.match_indices(" = ").map(|(i, _)| i + 3).collect();
            if !equals.is_empty() {
                let start = equals[n % equals.len()];
                // The value runs to the end of its line (comments included: they go too).
                let end = s[start..].find('\n').map_or(s.len(), |i| start + i);
                s.replace_range(start..end, HOSTILE[token]);
            }
        }
    }
    s
}

/// Parse, build and render at 4x3; any panic fails the property.
fn survive(text: &str) -> Result<(), TestCaseError> {
    match parse_scene(text, Path::new("fuzz.toml")) {
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(
                msg.starts_with("fuzz.toml"),
                "error without the file: {msg}"
            );
        }
        Ok(mut desc) => {
            // Keep the render tiny whatever the damage did to the settings.
            desc.render.width = 4;
            desc.render.height = 3;
            desc.render.samples = 1;
            desc.render.max_depth = desc.render.max_depth.min(4);
            if let Ok(scene) = Scene::build(desc) {
                let out = render(&scene, &RenderOptions::default());
                prop_assert_eq!(out.image.pixels.len(), 12);
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn damaged_scenes_never_panic(
        scene in 0..SCENES.len(),
        damages in prop::collection::vec(damage(), 1..4),
    ) {
        let mut text = SCENES[scene].to_string();
        for d in &damages {
            text = apply(&text, d);
        }
        survive(&text)?;
    }
}

/// The mutations really reach the reader: a hostile value in a known place is refused with
/// its line, so the property above is not passing on texts that never changed.
#[test]
fn a_hostile_value_is_located() {
    let text = apply(
        SCENES[1],
        &Damage::Value {
            n: 0,
            token: 0, // nan
        },
    );
    assert_ne!(text, SCENES[1]);
    let err = parse_scene(&text, Path::new("fuzz.toml")).unwrap_err();
    let msg = err.to_string();
    assert!(msg.starts_with("fuzz.toml:"), "{msg}");
    assert!(msg.contains("finite") || msg.contains("number"), "{msg}");
}
