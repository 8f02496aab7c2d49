//! The language parser recovers the generator's gold landmark categories and turn actions.
//!
//! Rates are printed (`cargo test -p nlslam-episodes --test parser_recovery -- --nocapture`)
//! and asserted above floors.

use nlslam_episodes::synthetic::SyntheticWorld;
use nlslam_episodes::{Episode, EpisodeGeneratorConfig, NavWorld, generate_set, read_jsonl};
use nlslam_language::{ActionKind, InferredGraph, RelationKind};
use std::collections::BTreeMap;
use std::path::Path;

/// Recovery rates over a set of episodes.
#[derive(Debug, Default)]
struct Recovery {
    episodes: usize,
    /// Gold landmarks whose category the parser also produced (multiset intersection).
    categories_found: usize,
    categories_gold: usize,
    /// Episodes whose sorted category multiset matches exactly.
    categories_exact: usize,
    /// Episodes whose sequence of turn actions matches exactly.
    turns_exact: usize,
    parse_errors: usize,
}

fn turns(g: &InferredGraph) -> Vec<ActionKind> {
    g.transitions
        .iter()
        .map(|t| t.action)
        .filter(|a| {
            matches!(
                a,
                ActionKind::TurnLeft | ActionKind::TurnRight | ActionKind::TurnAround
            )
        })
        .collect()
}

fn categories(g: &InferredGraph) -> BTreeMap<String, usize> {
    let mut m = BTreeMap::new();
    for l in &g.landmarks {
        *m.entry(l.category.clone()).or_insert(0) += 1;
    }
    m
}

fn recovery(eps: &[Episode], show_misses: usize) -> Recovery {
    let mut r = Recovery::default();
    let mut shown = 0;
    for e in eps {
        r.episodes += 1;
        let gold = categories(&e.gold);
        r.categories_gold += gold.values().sum::<usize>();
        let Ok(out) = nlslam_language::parse(&e.instruction) else {
            r.parse_errors += 1;
            continue;
        };
        let got = categories(&out.graph);
        r.categories_found += gold
            .iter()
            .map(|(c, n)| (*n).min(*got.get(c).unwrap_or(&0)))
            .sum::<usize>();
        let cat_ok = gold == got;
        let turn_ok = turns(&e.gold) == turns(&out.graph);
        r.categories_exact += cat_ok as usize;
        r.turns_exact += turn_ok as usize;
        if (!cat_ok || !turn_ok) && shown < show_misses {
            shown += 1;
            eprintln!(
                "miss: {}\n  gold {:?} {:?}\n  got  {:?} {:?}",
                e.instruction,
                gold,
                turns(&e.gold),
                got,
                turns(&out.graph)
            );
        }
    }
    eprintln!(
        "{} episodes: category recall {:.3}, exact categories {:.3}, exact turns {:.3}, parse errors {}",
        r.episodes,
        r.categories_found as f64 / r.categories_gold.max(1) as f64,
        r.categories_exact as f64 / r.episodes.max(1) as f64,
        r.turns_exact as f64 / r.episodes.max(1) as f64,
        r.parse_errors
    );
    r
}

fn assert_floors(r: &Recovery) {
    let n = r.episodes as f64;
    assert_eq!(r.parse_errors, 0);
    assert!(
        r.categories_found as f64 / r.categories_gold as f64 >= 0.98,
        "{r:?}"
    );
    assert!(r.categories_exact as f64 / n >= 0.95, "{r:?}");
    assert!(r.turns_exact as f64 / n >= 0.95, "{r:?}");
}

#[test]
fn parser_recovers_gold_on_synthetic_world() {
    let w = SyntheticWorld::two_rooms();
    let cfg = EpisodeGeneratorConfig {
        min_path_m: 3.0,
        max_path_m: 9.0,
        ..Default::default()
    };
    let eps = generate_set(&[&w as &dyn NavWorld], 200, 5, "rec", &cfg).unwrap();
    assert_floors(&recovery(&eps, 10));
}

/// The dense phrasings of the val_unseen / test config (several landmarks per clause: "past
/// the sofa, the lamp and the plant", "the door between the lamp and the shelf", "the table by
/// the rug"), on the synthetic world.
#[test]
fn parser_recovers_gold_of_dense_clauses_on_synthetic_world() {
    let w = SyntheticWorld::two_rooms();
    let cfg = EpisodeGeneratorConfig {
        min_path_m: 3.0,
        max_path_m: 9.0,
        max_landmarks: 12,
        landmark_prob: 1.0,
        past_prob: 0.9,
        past_group_max: 3,
        companion_prob: 0.8,
        between_prob: 1.0,
        companion_range_m: 4.0,
        terse_prob: 0.5,
        ..Default::default()
    };
    let eps = generate_set(&[&w as &dyn NavWorld], 200, 5, "dense", &cfg).unwrap();
    let plain = generate_set(
        &[&w as &dyn NavWorld],
        200,
        5,
        "dense",
        &EpisodeGeneratorConfig {
            min_path_m: 3.0,
            max_path_m: 9.0,
            ..Default::default()
        },
    )
    .unwrap();
    let objects = |v: &[Episode]| {
        v.iter().map(|e| e.gold.landmarks.len()).sum::<usize>() as f64 / v.len() as f64
    };
    let count = |f: &dyn Fn(&Episode) -> bool| eps.iter().filter(|e| f(e)).count();
    let between = count(&|e| {
        e.gold
            .relations
            .iter()
            .any(|r| r.relation == RelationKind::Between)
    });
    let past_group = count(&|e| {
        e.gold.waypoints.iter().any(|w| {
            e.gold
                .relations
                .iter()
                .filter(|r| r.waypoint == *w && r.relation == RelationKind::Past)
                .count()
                >= 2
        })
    });
    eprintln!(
        "objects {:.2} (default config {:.2}); episodes with between {between}, with a past group {past_group}",
        objects(&eps),
        objects(&plain)
    );
    // The knobs do name more landmarks per clause.
    assert!(objects(&eps) >= objects(&plain) + 0.5);
    assert!(between >= 10 && past_group >= 10, "{between} {past_group}");
    assert_floors(&recovery(&eps, 10));
}

#[test]
fn parser_recovers_gold_on_committed_sets() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../instructions");
    for name in [
        "smoke.jsonl",
        "oc2d.jsonl",
        "val_unseen.jsonl",
        "test.jsonl",
    ] {
        let path = root.join(name);
        if !path.exists() {
            eprintln!("{} not generated yet", path.display());
            continue;
        }
        let eps = read_jsonl(&path).unwrap();
        eprintln!("{name}:");
        assert_floors(&recovery(&eps, 10));
    }
}
