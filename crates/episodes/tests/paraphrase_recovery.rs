//! The parser on the hand-written paraphrase set (`instructions/paraphrase/`, issue 14): its
//! recovery of each episode's gold landmarks and actions, on the generator's instruction and on
//! the paraphrase of the same episode, reported on the held-out half only.
//!
//! `cargo test -p nlslam-episodes --test paraphrase_recovery -- --nocapture` prints the rates.

use nlslam_episodes::{Episode, read_jsonl};
use nlslam_language::{ActionKind, InferredGraph};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Landmark and action recovery over a set of (gold graph, instruction) pairs.
#[derive(Debug, Default, Clone, Copy)]
struct Recovery {
    episodes: usize,
    /// Gold landmarks whose category the parser also produced (multiset intersection).
    categories_found: usize,
    categories_gold: usize,
    /// Landmarks the parser produced (for precision).
    categories_parsed: usize,
    /// Episodes whose category multiset matches exactly.
    categories_exact: usize,
    /// Episodes whose sequence of turns (left, right, around) matches exactly.
    turns_exact: usize,
    /// Episodes whose sequence of turns, crossings and passes matches exactly.
    actions_exact: usize,
    parse_errors: usize,
}

impl Recovery {
    fn recall(&self) -> f64 {
        self.categories_found as f64 / self.categories_gold.max(1) as f64
    }
    fn precision(&self) -> f64 {
        self.categories_found as f64 / self.categories_parsed.max(1) as f64
    }
    fn share(&self, n: usize) -> f64 {
        n as f64 / self.episodes.max(1) as f64
    }
    fn line(&self) -> String {
        format!(
            "{} episodes: landmark recall {:.3}, precision {:.3}, exact landmarks {:.3}, exact turns {:.3}, exact actions {:.3}, parse errors {}",
            self.episodes,
            self.recall(),
            self.precision(),
            self.share(self.categories_exact),
            self.share(self.turns_exact),
            self.share(self.actions_exact),
            self.parse_errors
        )
    }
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

/// The actions that say where to go: turns, door crossings and passes, in order (`forward` and
/// `go_to` are left out: the generator writes "stop near X" as `forward`, the parser as `go_to`,
/// and both mean "go on to X").
fn actions(g: &InferredGraph) -> Vec<ActionKind> {
    g.transitions
        .iter()
        .map(|t| t.action)
        .filter(|a| !matches!(a, ActionKind::Forward | ActionKind::GoTo))
        .collect()
}

fn categories(g: &InferredGraph) -> BTreeMap<String, usize> {
    let mut m = BTreeMap::new();
    for l in &g.landmarks {
        *m.entry(l.category.clone()).or_insert(0) += 1;
    }
    m
}

fn recovery<'a>(
    items: impl IntoIterator<Item = (&'a Episode, &'a str)>,
    label: &str,
    show_misses: usize,
) -> Recovery {
    let mut r = Recovery::default();
    let mut shown = 0;
    for (e, text) in items {
        r.episodes += 1;
        let gold = categories(&e.gold);
        r.categories_gold += gold.values().sum::<usize>();
        let Ok(out) = nlslam_language::parse(text) else {
            r.parse_errors += 1;
            continue;
        };
        let got = categories(&out.graph);
        r.categories_parsed += got.values().sum::<usize>();
        r.categories_found += gold
            .iter()
            .map(|(c, n)| (*n).min(*got.get(c).unwrap_or(&0)))
            .sum::<usize>();
        let cat_ok = gold == got;
        let turn_ok = turns(&e.gold) == turns(&out.graph);
        let act_ok = actions(&e.gold) == actions(&out.graph);
        r.categories_exact += cat_ok as usize;
        r.turns_exact += turn_ok as usize;
        r.actions_exact += act_ok as usize;
        if (!cat_ok || !act_ok) && shown < show_misses {
            shown += 1;
            eprintln!(
                "{label} miss {}: {text}\n  gold {:?} {:?}\n  got  {:?} {:?}",
                e.id,
                gold,
                actions(&e.gold),
                got,
                actions(&out.graph)
            );
        }
    }
    eprintln!("{label}: {}", r.line());
    r
}

/// The episodes of one half with their paraphrases, in oc2d order.
fn half(name: &str) -> Vec<(Episode, String)> {
    let eps = read_jsonl(root().join("instructions/oc2d.jsonl")).unwrap();
    let text =
        std::fs::read_to_string(root().join(format!("instructions/paraphrase/{name}.jsonl")))
            .unwrap();
    let mut para: HashMap<String, String> = HashMap::new();
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        para.insert(
            v["id"].as_str().unwrap().to_string(),
            v["instruction"].as_str().unwrap().to_string(),
        );
    }
    let out: Vec<(Episode, String)> = eps
        .into_iter()
        .filter_map(|e| para.remove(&e.id).map(|p| (e, p)))
        .collect();
    assert!(para.is_empty(), "ids not in oc2d.jsonl: {:?}", para.keys());
    out
}

/// The committed split rule: block `i div 14` odd is held out.
#[test]
fn halves_follow_the_committed_rule() {
    for (name, odd) in [("dev", false), ("heldout", true)] {
        let h = half(name);
        assert_eq!(h.len(), 98, "{name}");
        for (e, p) in &h {
            let i: usize = e.id.strip_prefix("oc2d-").unwrap().parse().unwrap();
            assert_eq!((i / 14) % 2 == 1, odd, "{name}: {}", e.id);
            assert!(!p.trim().is_empty() && *p != e.instruction, "{}", e.id);
        }
    }
}

/// The dev half, with its misses printed: the half the parser is developed on.
#[test]
fn parser_recovery_on_dev_paraphrases() {
    let h = half("dev");
    recovery(
        h.iter().map(|(e, _)| (e, e.instruction.as_str())),
        "dev templated",
        5,
    );
    recovery(
        h.iter().map(|(e, p)| (e, p.as_str())),
        "dev paraphrased",
        40,
    );
}

/// The held-out half: rates only (no misses printed, so that it is not developed on).
#[test]
fn parser_recovery_on_held_out_paraphrases() {
    let h = half("heldout");
    let templated = recovery(
        h.iter().map(|(e, _)| (e, e.instruction.as_str())),
        "held-out templated",
        0,
    );
    let paraphrased = recovery(
        h.iter().map(|(e, p)| (e, p.as_str())),
        "held-out paraphrased",
        0,
    );
    assert_eq!(templated.parse_errors + paraphrased.parse_errors, 0);
}

/// The generator's paraphrase mode (`paraphrase_prob`): same routes and gold structure as the
/// templates, other words; the parser's recovery on it is printed and held above a floor.
#[test]
fn generator_paraphrase_mode_rewords_and_the_parser_still_reads_it() {
    use nlslam_episodes::synthetic::SyntheticWorld;
    use nlslam_episodes::{EpisodeGeneratorConfig, NavWorld, generate_set};
    let w = SyntheticWorld::two_rooms();
    let cfg = |p: f64| EpisodeGeneratorConfig {
        min_path_m: 3.0,
        max_path_m: 9.0,
        paraphrase_prob: p,
        ..Default::default()
    };
    let plain = generate_set(&[&w as &dyn NavWorld], 200, 5, "para", &cfg(0.0)).unwrap();
    let para = generate_set(&[&w as &dyn NavWorld], 200, 5, "para", &cfg(0.5)).unwrap();
    let changed = plain
        .iter()
        .zip(&para)
        .filter(|(a, b)| a.instruction != b.instruction)
        .count();
    for (a, b) in plain.iter().zip(&para) {
        // the same episode: route, goal and the gold graph's structure and categories
        assert_eq!(a.reference_path, b.reference_path);
        assert_eq!(a.gold.transitions, b.gold.transitions);
        assert_eq!(a.gold.relations, b.gold.relations);
        let cats = |e: &Episode| categories(&e.gold);
        assert_eq!(cats(a), cats(b));
    }
    assert!(changed >= 150, "only {changed} of 200 reworded");
    let t = recovery(
        plain.iter().map(|e| (e, e.instruction.as_str())),
        "generator templated",
        0,
    );
    let p = recovery(
        para.iter().map(|e| (e, e.instruction.as_str())),
        "generator paraphrased",
        10,
    );
    assert_eq!(t.parse_errors + p.parse_errors, 0);
    assert!(p.recall() >= 0.85, "{}", p.line());
}
