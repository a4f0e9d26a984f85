//! Tiles merge exactly: for every example scene, every sampler, filter and adaptive
//! sampling, the tiles of `N` = 1, 2, 7 and 16, written as OpenEXR parts, read back and
//! merged, encode to the very bytes (PNG and EXR) of one whole render.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use whitted::farm::merge::{MergeError, assemble, read_tile};
use whitted::farm::{TileSpec, tiles, write_tile};
use whitted::io::exr_parts::{ImagePart, write_part};
use whitted::io::image_out::encode;
use whitted::io::{ImageFormat, load_scene_file};
use whitted::render::{RenderOptions, render, render_region};
use whitted::sampling::Adaptive;
use whitted::sampling::SamplerKind;
use whitted::sampling::{Filter, FilterKind};
use whitted::scene::{Scene, SceneDesc};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("whitted-tiles-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn small(mut desc: SceneDesc) -> SceneDesc {
    desc.render.width = 32;
    desc.render.height = 24;
    desc.render.samples = desc.render.samples.min(4);
    desc
}

fn attrs(seed: u64) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("scene".into(), "test".into()),
        ("samples".into(), "4".into()),
        ("seed".into(), seed.to_string()),
        ("frame".into(), "-".into()),
    ])
}

/// Renders `scene` whole and in `n` tiles through files in `dir`; asserts equal bytes.
fn assert_tiles_merge_exactly(scene: &Scene, n: u32, dir: &Path, what: &str) {
    let opts = RenderOptions {
        threads: Some(2),
        ..Default::default()
    };
    let whole = render(scene, &opts).image;
    let (w, h) = (scene.settings.width, scene.settings.height);
    let mut read = Vec::new();
    for index in 1..=n {
        let spec = TileSpec { index, count: n };
        let rect = spec.rect(w, h).unwrap();
        let part = render_region(scene, &opts, rect).image;
        let path = dir.join(format!("t{index}of{n}.exr"));
        write_tile(&path, part, (w, h), spec, attrs(0)).unwrap();
        read.push(read_tile(&path).unwrap());
    }
    read.reverse(); // any order
    let merged = assemble(&read).unwrap();
    for format in [ImageFormat::Png, ImageFormat::Exr] {
        assert!(
            encode(&merged, format).unwrap() == encode(&whole, format).unwrap(),
            "{what}: {n} tiles merged differ from the whole render as {format:?}"
        );
    }
}

#[test]
fn every_example_scene_merges_exactly_from_1_2_7_and_16_tiles() {
    let dir = temp_dir("examples");
    let mut scenes: Vec<PathBuf> = std::fs::read_dir("scenes")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 10, "the example scenes are found");
    for path in scenes {
        let desc = small(load_scene_file(&path).unwrap());
        let scene = Scene::build(desc).unwrap();
        for n in [1, 2, 7, 16] {
            assert_tiles_merge_exactly(&scene, n, &dir, &path.display().to_string());
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_sampler_filter_and_adaptive_sampling_merges_exactly() {
    let dir = temp_dir("variants");
    let base = small(load_scene_file(Path::new("scenes/lecture.toml")).unwrap());
    for sampler in SamplerKind::NAMES {
        for filter in FilterKind::NAMES {
            for adaptive in [false, true] {
                let mut desc = base.clone();
                desc.render.sampler = SamplerKind::from_name(sampler).unwrap();
                let kind = FilterKind::from_name(filter).unwrap();
                desc.render.filter = Filter::new(kind, kind.default_radius());
                if adaptive {
                    desc.render.adaptive = Some(Adaptive {
                        threshold: 0.05,
                        max_depth: 2,
                    });
                }
                let scene = Scene::build(desc).unwrap();
                let what = format!("{sampler}, {filter}, adaptive {adaptive}");
                for n in [1, 2, 7, 16] {
                    assert_tiles_merge_exactly(&scene, n, &dir, &what);
                }
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Writes tiles 1..=n of an 8×6 flat image, with `seed` in their attributes.
fn flat_tiles(dir: &Path, n: u32, seed: u64) -> Vec<PathBuf> {
    (1..=n)
        .map(|index| {
            let spec = TileSpec { index, count: n };
            let (x0, y0, x1, y1) = spec.rect(8, 6).unwrap();
            let path = dir.join(format!("s{seed}_t{index}of{n}.exr"));
            let image = whitted::sampling::Image::new(x1 - x0, y1 - y0);
            write_tile(&path, image, (8, 6), spec, attrs(seed)).unwrap();
            path
        })
        .collect()
}

fn merge_err(paths: &[PathBuf]) -> MergeError {
    let tiles: Result<Vec<_>, _> = paths.iter().map(|p| read_tile(p)).collect();
    match tiles {
        Err(e) => e,
        Ok(t) => assemble(&t).expect_err("the merge is refused"),
    }
}

#[test]
fn missing_duplicated_overlapping_and_foreign_tiles_are_refused_by_name() {
    let dir = temp_dir("refuse");
    let four = flat_tiles(&dir, 4, 0);
    let other_seed = flat_tiles(&dir, 4, 9);
    let two = flat_tiles(&dir, 2, 0);
    // Missing: tile 3 of 4.
    let e = merge_err(&[four[0].clone(), four[1].clone(), four[3].clone()]);
    assert!(
        matches!(e, MergeError::Missing { missing, .. } if missing.index == 3),
        "{e}"
    );
    // Duplicated.
    let e = merge_err(&[
        four[0].clone(),
        four[1].clone(),
        four[1].clone(),
        four[2].clone(),
    ]);
    assert!(matches!(e, MergeError::Duplicate { .. }), "{e}");
    assert_eq!(e.path(), Some(four[1].as_path()));
    // Foreign: another seed, another tile count.
    let e = merge_err(&[
        four[0].clone(),
        four[1].clone(),
        other_seed[2].clone(),
        four[3].clone(),
    ]);
    assert!(
        matches!(&e, MergeError::Foreign { key, .. } if key == "seed"),
        "{e}"
    );
    assert_eq!(e.path(), Some(other_seed[2].as_path()));
    let e = merge_err(&[four[0].clone(), two[1].clone()]);
    assert!(
        matches!(&e, MergeError::Foreign { key, .. } if key == "tile count"),
        "{e}"
    );
    // Overlapping: a part whose data window is not its tile's place.
    let (x0, y0, x1, y1) = TileSpec { index: 2, count: 4 }.rect(8, 6).unwrap();
    let mut a = attrs(0);
    a.insert("tile".into(), "2/4".into());
    a.insert("size".into(), "8x6".into());
    let shifted = dir.join("shifted.exr");
    write_part(
        &shifted,
        &ImagePart {
            full: (8, 6),
            origin: (x0 - 1, y0),
            image: whitted::sampling::Image::new(x1 - x0 + 1, y1 - y0),
            attributes: a,
        },
    )
    .unwrap();
    let e = merge_err(&[
        four[0].clone(),
        shifted.clone(),
        four[2].clone(),
        four[3].clone(),
    ]);
    assert!(matches!(e, MergeError::Misplaced { .. }), "{e}");
    assert!(e.to_string().contains("shifted.exr"), "{e}");
    // Not there at all.
    let gone = dir.join("gone.exr");
    let e = merge_err(std::slice::from_ref(&gone));
    assert_eq!(e.path(), Some(gone.as_path()));
    // The layout the files were cut with is the library's.
    assert_eq!(tiles::grid(8, 6, 4), Ok((2, 2)));
    std::fs::remove_dir_all(&dir).unwrap();
}
