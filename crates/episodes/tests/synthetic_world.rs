//! The generator end to end on the synthetic two-room world (independent of the world files).

use nlslam_episodes::synthetic::SyntheticWorld;
use nlslam_episodes::{
    DatasetStats, EpisodeGeneratorConfig, NavWorld, generate_set, read_jsonl, validate_in_world,
    write_jsonl,
};

fn set(seed: u64, n: usize) -> Vec<nlslam_episodes::Episode> {
    let w = SyntheticWorld::two_rooms();
    let cfg = EpisodeGeneratorConfig {
        min_path_m: 3.0,
        max_path_m: 9.0,
        ..Default::default()
    };
    generate_set(&[&w as &dyn NavWorld], n, seed, "syn", &cfg).unwrap()
}

#[test]
fn every_episode_is_valid_and_names_its_goal_last() {
    let w = SyntheticWorld::two_rooms();
    let eps = set(7, 60);
    for e in &eps {
        validate_in_world(e, &w, 0.3).unwrap_or_else(|err| panic!("{err}\n{e:?}"));
        let goal_cat = &w
            .objects()
            .iter()
            .find(|o| o.id == e.goal_object)
            .unwrap()
            .category;
        let text = e.instruction.trim_end_matches('.');
        let last_lm = e.gold.landmarks.iter().find(|l| {
            e.gold_landmark_objects[e.gold.landmarks.iter().position(|x| x.id == l.id).unwrap()]
                == e.goal_object
        });
        assert_eq!(&last_lm.unwrap().category, goal_cat);
        // The goal's phrase is the last landmark phrase in the text.
        let phrase = &last_lm.unwrap().phrase;
        let pos = text.rfind(phrase.as_str()).unwrap();
        for l in &e.gold.landmarks {
            if l.phrase != *phrase {
                assert!(
                    text.find(l.phrase.as_str()).unwrap() < pos,
                    "{}",
                    e.instruction
                );
            }
        }
    }
    let stats = DatasetStats::compute(&eps, &Default::default());
    eprintln!("{}", stats.summary());
    for e in eps.iter().take(8) {
        eprintln!("{} | {:?}", e.instruction, e.tags);
    }
    assert!(stats.objects >= 1.5, "{}", stats.summary());
    assert!(stats.turns > 0.2, "{}", stats.summary());
}

#[test]
fn same_seed_same_file_different_seed_different_file() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    write_jsonl(&a, &set(3, 20)).unwrap();
    write_jsonl(&b, &set(3, 20)).unwrap();
    write_jsonl(&c, &set(4, 20)).unwrap();
    let (fa, fb, fc) = (
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        std::fs::read(&c).unwrap(),
    );
    assert_eq!(fa, fb);
    assert_ne!(fa, fc);
    assert_eq!(read_jsonl(&a).unwrap(), set(3, 20));
}

#[test]
fn door_crossings_become_go_through() {
    use nlslam_language::ActionKind;
    let eps = set(11, 40);
    let mut crossing = 0;
    for e in &eps {
        let crosses = (e.start.x_m < 4.0) != (e.goal[0] < 4.0);
        let through = e
            .gold
            .transitions
            .iter()
            .any(|t| t.action == ActionKind::GoThrough);
        assert_eq!(crosses, through, "{}", e.instruction);
        crossing += crosses as usize;
    }
    assert!(crossing > 5);
}
