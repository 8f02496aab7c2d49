//! The `val_unseen` and `test` split worlds (`worlds/val_unseen/`, `worlds/test/`): each file is
//! what the generator (procedural worlds) or the importer (real floor plans: HouseExpo rasters
//! with the default `ImportConfig`, ROS SLAM maps with a crop and a room capacity) makes from
//! what it records, the splits are disjoint from each other and from
//! the train worlds (`worlds/*.json`), and have the sizes issue 13 asks for. Regenerate with
//! `NLSLAM_REGENERATE_WORLDS=1 cargo test -p nlslam-world --test splits`.

use nlslam_world::*;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn worlds_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds")
}

fn maps() -> PathBuf {
    nlslam_shared_data::path("maps")
}

fn houseexpo(id: &str) -> PathBuf {
    maps().join("houseexpo/raster").join(format!("{id}.yaml"))
}

/// What a split world is made from.
enum Recipe {
    Procedural(LayoutKind, u64),
    /// A HouseExpo raster by id, imported with this seed.
    HouseExpo(&'static str, u64),
    /// A ROS map_server map (YAML under `../shared/data/maps/`), imported with this seed and
    /// the default `ImportConfig` but for `crop_m` and `furniture.max_per_room`:
    /// `nlslam world import-ros MAP.yaml --seed S --set import.crop_m=[..]
    /// --set import.furniture.max_per_room=N --out worlds/SPLIT/STEM.json`.
    Ros {
        yaml: &'static str,
        seed: u64,
        crop_m: Option<[f64; 4]>,
        max_per_room: usize,
    },
}

impl Recipe {
    fn import_config(&self) -> ImportConfig {
        let mut c = ImportConfig::default();
        if let Recipe::Ros {
            crop_m,
            max_per_room,
            ..
        } = self
        {
            c.crop_m = *crop_m;
            c.furniture.max_per_room = *max_per_room;
        }
        c
    }
}

/// The split lists: (split, file stem, recipe). Seeds and plans never used by the train split
/// (houses 100–109, offices 200–203, no real plans).
fn recipes() -> Vec<(&'static str, String, Recipe)> {
    use Recipe::*;
    let mut v = Vec::new();
    for i in 0..6 {
        v.push((
            "val_unseen",
            format!("house_{:02}", 30 + i),
            Procedural(LayoutKind::House, 300 + i),
        ));
    }
    for i in 0..2 {
        v.push((
            "val_unseen",
            format!("office_{:02}", 30 + i),
            Procedural(LayoutKind::Office, 400 + i),
        ));
    }
    for id in [
        "17bed9df1e0c637ade13359e6fb90dee",
        "2b2708ca22bd10a1ed478e325fe4d817",
        "68a295672614b984936fc05b8e7ee6a4",
        "76ef973a635961095258642b9366fa76",
    ] {
        v.push((
            "val_unseen",
            format!("houseexpo_{}", &id[..8]),
            HouseExpo(id, 1),
        ));
    }
    // The offices and corridors of Willow Garage's north-west wing (a SLAM map with laser-ray
    // artefacts), 20.5 x 16.5 m of the 58 x 47 m floor.
    v.push((
        "val_unseen",
        "willow_offices".to_string(),
        Ros {
            yaml: "willow_garage/willow-full-0.05.yaml",
            seed: 1,
            crop_m: Some([7.5, 30.0, 28.0, 46.5]),
            max_per_room: 20,
        },
    ));
    for i in 0..9 {
        v.push((
            "test",
            format!("house_{:02}", 50 + i),
            Procedural(LayoutKind::House, 500 + i),
        ));
    }
    for i in 0..3 {
        v.push((
            "test",
            format!("office_{:02}", 50 + i),
            Procedural(LayoutKind::Office, 600 + i),
        ));
    }
    for id in [
        "b483e3de6e1fa343b9ac310b7eeb3bf0",
        "c4513f5dfd084681ed2d0c24e85b9cf7",
        "f692458e0c3a983bc67071d39f585936",
        "2f4c7e9107e7c662341a6db410acf706",
        "1bc09701bb4885210331bd1ac2a87a53",
        "e34451ea842f4dd561e928f5f64682b5",
        "caeb961ca077643a41af4a20f905304f",
        "f841045c9d09c218d18a107dce9f263c",
    ] {
        v.push(("test", format!("houseexpo_{}", &id[..8]), HouseExpo(id, 2)));
    }
    // Two AWS RoboMaker SLAM maps, whole: a furnished one-storey house and a bookstore. Their
    // wide openings segment into one or two rooms, so a room holds up to 40 objects.
    for (stem, yaml) in [
        ("aws_small_house", "aws_small_house/map.yaml"),
        ("aws_bookstore", "aws_bookstore/map.yaml"),
    ] {
        v.push((
            "test",
            stem.to_string(),
            Ros {
                yaml,
                seed: 2,
                crop_m: None,
                max_per_room: 40,
            },
        ));
    }
    v
}

fn make(path: &Path, stem: &str, r: &Recipe) -> World {
    match r {
        Recipe::Procedural(kind, seed) => {
            generate(stem, *seed, &WorldGeneratorConfig::for_kind(*kind)).unwrap()
        }
        Recipe::HouseExpo(id, seed) => {
            let yaml = houseexpo(id);
            let mut w = import_ros(&yaml, *seed, &ImportConfig::default()).unwrap();
            w.generator.source = Some(source_relative_to(path, &yaml));
            w
        }
        Recipe::Ros { yaml, seed, .. } => {
            let yaml = maps().join(yaml);
            let mut w = import_ros(&yaml, *seed, &r.import_config()).unwrap();
            w.generator.source = Some(source_relative_to(path, &yaml));
            w
        }
    }
}

#[test]
fn split_worlds_match_their_recipes_and_never_overlap() {
    let regenerate = std::env::var_os("NLSLAM_REGENERATE_WORLDS").is_some();
    let mut sources = BTreeSet::new();
    // The train split's generator seeds.
    for f in std::fs::read_dir(worlds_dir()).unwrap() {
        let p = f.unwrap().path();
        if p.extension().is_some_and(|x| x == "json") {
            let w = World::load(&p).unwrap();
            assert!(sources.insert(format!("{:?}:{:?}", w.generator.kind, w.generator.seed)));
        }
    }
    let (mut n_val, mut n_test, mut real_val, mut real_test) = (0, 0, 0, 0);
    let mut ros = BTreeSet::new();
    for (split, stem, recipe) in recipes() {
        let dir = worlds_dir().join(split);
        let path = dir.join(format!("{stem}.json"));
        let w = make(&path, &stem, &recipe);
        if regenerate {
            std::fs::create_dir_all(&dir).unwrap();
            w.save(&path).unwrap();
        }
        let shipped = World::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            shipped.to_json_string(),
            w.to_json_string(),
            "{split}/{stem} differs from its recipe"
        );
        let key = match &recipe {
            Recipe::Procedural(..) => format!("{:?}:{:?}", w.generator.kind, w.generator.seed),
            Recipe::HouseExpo(id, _) => id.to_string(),
            Recipe::Ros { yaml, .. } => yaml.to_string(),
        };
        assert!(sources.insert(key), "{split}/{stem} overlaps another world");
        let real = !matches!(recipe, Recipe::Procedural(..));
        if matches!(recipe, Recipe::Ros { .. }) {
            ros.insert(split);
        }
        let src = w.generator.source.clone().unwrap_or_default();
        assert!(!src.starts_with('/'), "{src}");
        match split {
            "val_unseen" => (n_val, real_val) = (n_val + 1, real_val + usize::from(real)),
            _ => (n_test, real_test) = (n_test + 1, real_test + usize::from(real)),
        }
    }
    assert!(n_val >= 12 && real_val >= 4, "{n_val} {real_val}");
    assert!(n_test >= 20 && real_test >= 8, "{n_test} {real_test}");
    // Both kinds of real plan: HouseExpo rasters and ROS SLAM maps in each split.
    assert_eq!(ros.len(), 2, "a ROS map in each split: {ros:?}");
    // Nothing else in the split folders.
    for split in ["val_unseen", "test"] {
        let n = std::fs::read_dir(worlds_dir().join(split)).unwrap().count();
        let listed = recipes().iter().filter(|r| r.0 == split).count();
        assert_eq!(n, listed, "worlds/{split} holds files no recipe makes");
    }
}
