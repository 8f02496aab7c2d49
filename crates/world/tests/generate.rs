//! The procedural generator: determinism, connectivity, confusers, and the shipped worlds.

use nlslam_world::*;
use std::path::PathBuf;

fn worlds_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds")
}

#[test]
fn same_seed_same_world_different_seed_different_world() {
    let c = WorldGeneratorConfig::house();
    let a = generate("h", 7, &c).unwrap();
    let b = generate("h", 7, &c).unwrap();
    assert_eq!(a.to_json_string(), b.to_json_string());
    let d = generate("h", 8, &c).unwrap();
    assert_ne!(a.to_json_string(), d.to_json_string());
}

#[test]
fn generated_worlds_are_connected_and_have_confusers() {
    let voc = Vocabulary::builtin();
    for (kind, seed) in [
        (LayoutKind::House, 1),
        (LayoutKind::House, 2),
        (LayoutKind::Office, 3),
    ] {
        let c = WorldGeneratorConfig::for_kind(kind);
        let w = generate("t", seed, &c).unwrap();
        w.validate().unwrap();
        let (lo, hi) = w.bounds().unwrap();
        let side = (hi.x - lo.x).max(hi.y - lo.y);
        assert!(side >= c.side_min_m && side <= c.side_max_m + 0.2, "{side}");
        assert!(w.rooms.len() >= c.rooms_min && w.rooms.len() <= c.rooms_max);
        assert!(w.doorways.len() >= w.rooms.len() - 1);
        let nav = NavigableGrid::from_world(&w, &GridConfig::default()).unwrap();
        assert_eq!(nav.num_components(), 1, "{kind:?} {seed}");
        // Every room is reachable: it holds navigable cells.
        for r in &w.rooms {
            let c = r.polygon.centroid();
            assert!(
                nav.nearest_navigable(c)
                    .is_some_and(|p| r.polygon.contains(p) || (p - c).norm() < 2.0),
                "{}",
                r.name
            );
        }
        // Doors in every doorway, non-blocking.
        assert_eq!(
            w.objects.iter().filter(|o| o.category == "door").count(),
            w.doorways.len()
        );
        assert!(
            w.objects
                .iter()
                .filter(|o| o.category == "door")
                .all(|o| !o.blocking)
        );
        // Several instances of some category, and at least one look-alike pair.
        let counts = w.category_counts();
        assert!(
            counts.iter().any(|(k, &n)| k != "door" && n >= 3),
            "{counts:?}"
        );
        let pair = counts
            .keys()
            .any(|a| counts.keys().any(|b| voc.are_look_alikes(a, b)));
        assert!(pair, "{counts:?}");
        // Objects stand in their room, categories fit the room kind, attributes allowed.
        for o in &w.objects {
            let cat = voc.category(&o.category).unwrap();
            let room = w.rooms.iter().find(|r| r.name == o.room).unwrap();
            assert!(
                cat.rooms.contains(&room.kind),
                "{} in {}",
                o.category,
                room.kind
            );
            assert!(
                o.attributes.iter().all(|a| cat.allows_attribute(a)),
                "{o:?}"
            );
            assert_eq!(o.blocking, cat.blocking);
        }
        assert!(w.objects.len() >= 15, "{}", w.objects.len());
    }
}

#[test]
fn house_has_television_and_fireplace() {
    let w = generate("h", 11, &WorldGeneratorConfig::house()).unwrap();
    let counts = w.category_counts();
    assert!(
        counts.contains_key("television") && counts.contains_key("fireplace"),
        "{counts:?}"
    );
}

/// The shipped worlds: each equals what the generator makes from its recorded seed, so they
/// can be regenerated with `nlslam world generate` (or `NLSLAM_REGENERATE_WORLDS=1 cargo test`).
#[test]
fn shipped_worlds_match_the_generator() {
    let regenerate = std::env::var_os("NLSLAM_REGENERATE_WORLDS").is_some();
    let list: Vec<(String, LayoutKind, u64)> = (0..10)
        .map(|i| (format!("house_{i:02}"), LayoutKind::House, 100 + i))
        .chain((0..4).map(|i| (format!("office_{i:02}"), LayoutKind::Office, 200 + i)))
        .collect();
    for (name, kind, seed) in list {
        let w = generate(&name, seed, &WorldGeneratorConfig::for_kind(kind)).unwrap();
        let path = worlds_dir().join(format!("{name}.json"));
        if regenerate {
            w.save(&path).unwrap();
        }
        let shipped = World::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(shipped.generator.seed, Some(seed));
        assert_eq!(shipped.generator.version, GENERATOR_VERSION);
        assert_eq!(
            shipped.to_json_string(),
            w.to_json_string(),
            "{name} differs from the generator"
        );
    }
}
