//! Empirical detector statistics against the configured values, over many seeded draws.

use nlslam_seed::{Purpose, Stream};
use nlslam_sim::{Aabb, BoxScene, Detector, DetectorConfig, DetectorMode, Pose2, Sighting};
use nlslam_world::{Vocabulary, WorldObject};

const DRAWS: usize = 6000;

fn landmark(id: u32, category: &str, range: f64, bearing_deg: f64) -> WorldObject {
    let b = bearing_deg.to_radians();
    WorldObject {
        attributes: vec!["blue".into(), "wooden".into()],
        ..WorldObject::point(
            id,
            category,
            [10.0 + range * b.cos(), 10.0 + range * b.sin()],
        )
    }
}

fn robot() -> Pose2 {
    Pose2::new(10.0, 10.0, 0.0)
}

fn open_field() -> BoxScene {
    BoxScene::room(20.0, 20.0, 0.1)
}

fn quiet() -> DetectorConfig {
    DetectorConfig {
        false_positives_per_step: 0.0,
        misclassification_prob: 0.0,
        attribute_drop_prob: 0.0,
        ..DetectorConfig::default()
    }
}

fn draws(det: &Detector, scene: &BoxScene, seed: u64) -> Vec<Vec<Sighting>> {
    let mut rng = Stream::new(seed, "stats", Purpose::Detector);
    (0..DRAWS)
        .map(|_| det.detect(scene, &robot(), &mut rng))
        .collect()
}

/// Binomial tolerance: 4.5 standard errors.
fn binomial_tol(p: f64, n: usize) -> f64 {
    4.5 * (p * (1.0 - p) / n as f64).sqrt().max(1e-3)
}

fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    (
        m,
        (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

#[test]
fn detection_rate_falls_with_range_as_configured() {
    let cfg = quiet();
    let ranges = [0.5, 1.5, 2.5, 3.5, 4.5];
    let lms: Vec<WorldObject> = ranges
        .iter()
        .enumerate()
        .map(|(i, &r)| landmark(i as u32, "chair", r, -30.0 + 15.0 * i as f64))
        .collect();
    let det = Detector::new(&cfg, Vocabulary::builtin(), lms);
    let all = draws(&det, &open_field(), 1);
    for (i, &r) in ranges.iter().enumerate() {
        let hits = all
            .iter()
            .filter(|d| d.iter().any(|x| x.truth == Some(i as u32)))
            .count();
        let rate = hits as f64 / DRAWS as f64;
        let want = cfg.detection_probability(r);
        assert!(
            (rate - want).abs() < binomial_tol(want, DRAWS),
            "range {r}: rate {rate} vs {want}"
        );
    }
}

#[test]
fn range_and_bearing_noise_grow_with_range() {
    let cfg = DetectorConfig {
        p_near: 1.0,
        p_far: 1.0,
        ..quiet()
    };
    for (r, bearing_deg) in [(1.0, 20.0), (4.0, -10.0)] {
        let det = Detector::new(
            &cfg,
            Vocabulary::builtin(),
            vec![landmark(7, "sofa", r, bearing_deg)],
        );
        let all = draws(&det, &open_field(), 2);
        assert!(all.iter().all(|d| d.len() == 1));
        let re: Vec<f64> = all.iter().map(|d| d[0].range_m - r).collect();
        let be: Vec<f64> = all
            .iter()
            .map(|d| d[0].bearing_rad - bearing_deg.to_radians())
            .collect();
        let (mr, sr) = mean_sd(&re);
        let (mb, sb) = mean_sd(&be);
        let (want_r, want_b) = (cfg.range_sigma_at(r), cfg.bearing_sigma_at(r));
        let n = DRAWS as f64;
        assert!(mr.abs() < 4.5 * want_r / n.sqrt(), "range bias {mr} at {r}");
        assert!(
            mb.abs() < 4.5 * want_b / n.sqrt(),
            "bearing bias {mb} at {r}"
        );
        // σ of a sample SD ≈ σ/√(2n): 4.5 of those is ≈ 4 %.
        assert!(
            (sr / want_r - 1.0).abs() < 0.045,
            "range σ {sr} vs {want_r} at {r}"
        );
        assert!(
            (sb / want_b - 1.0).abs() < 0.045,
            "bearing σ {sb} vs {want_b} at {r}"
        );
    }
}

#[test]
fn misclassification_follows_the_look_alike_table() {
    let cfg = DetectorConfig {
        p_near: 1.0,
        p_far: 1.0,
        misclassification_prob: 0.25,
        ..quiet()
    };
    let vocab = Vocabulary::builtin();
    let det = Detector::new(
        &cfg,
        vocab,
        vec![
            landmark(1, "television", 2.0, 0.0),
            landmark(2, "door", 2.0, 30.0),
        ],
    );
    let all = draws(&det, &open_field(), 3);
    let mut wrong = 0;
    let mut as_fireplace = 0;
    for d in &all {
        for x in d {
            match x.truth {
                Some(1) if x.label != "television" => {
                    assert!(vocab.are_look_alikes("television", &x.label), "{}", x.label);
                    wrong += 1;
                    as_fireplace += usize::from(x.label == "fireplace");
                }
                // A door has no look-alikes: never confused.
                Some(2) => assert_eq!(x.label, "door"),
                _ => {}
            }
        }
    }
    let rate = wrong as f64 / DRAWS as f64;
    assert!((rate - 0.25).abs() < binomial_tol(0.25, DRAWS), "{rate}");
    // Two look-alikes (fireplace, monitor), chosen uniformly.
    let share = as_fireplace as f64 / wrong as f64;
    assert!((share - 0.5).abs() < binomial_tol(0.5, wrong), "{share}");
}

#[test]
fn attributes_are_dropped_independently() {
    let cfg = DetectorConfig {
        p_near: 1.0,
        p_far: 1.0,
        attribute_drop_prob: 0.3,
        ..quiet()
    };
    let det = Detector::new(
        &cfg,
        Vocabulary::builtin(),
        vec![landmark(1, "chair", 1.0, 0.0)],
    );
    let all = draws(&det, &open_field(), 4);
    let kept: usize = all.iter().map(|d| d[0].attributes.len()).sum();
    let rate = kept as f64 / (2 * DRAWS) as f64;
    assert!((rate - 0.7).abs() < binomial_tol(0.7, 2 * DRAWS), "{rate}");
    for d in &all {
        for a in &d[0].attributes {
            assert!(a == "blue" || a == "wooden");
        }
    }
}

#[test]
fn false_positives_have_the_configured_rate_and_stay_in_view() {
    let cfg = DetectorConfig {
        false_positives_per_step: 0.4,
        ..DetectorConfig::default()
    };
    let vocab = Vocabulary::builtin();
    let det = Detector::new(&cfg, vocab, Vec::new());
    let all = draws(&det, &open_field(), 5);
    let fps: Vec<&Sighting> = all.iter().flatten().collect();
    let rate = fps.len() as f64 / DRAWS as f64;
    // Poisson: variance = mean.
    assert!(
        (rate - 0.4).abs() < 4.5 * (0.4 / DRAWS as f64).sqrt(),
        "{rate}"
    );
    let half_fov = cfg.fov_deg.to_radians() / 2.0;
    let mut near = 0;
    for f in &fps {
        assert_eq!(f.truth, None);
        let cat = vocab.category(&f.label).expect("a vocabulary word");
        assert!(f.attributes.iter().all(|a| cat.allows_attribute(a)));
        assert!(f.range_m >= 0.0 && f.range_m <= cfg.max_range_m);
        assert!(f.bearing_rad.abs() <= half_fov);
        near += usize::from(f.range_m < cfg.max_range_m / 2.0);
    }
    // Uniform over the sector's area: a quarter of them within half the range.
    let share = near as f64 / fps.len() as f64;
    assert!(
        (share - 0.25).abs() < binomial_tol(0.25, fps.len()),
        "{share}"
    );
    // Oracle mode never invents detections.
    let oracle = Detector::new(
        &DetectorConfig {
            mode: DetectorMode::Oracle,
            ..cfg
        },
        vocab,
        Vec::new(),
    );
    assert!(
        draws(&oracle, &open_field(), 5)
            .iter()
            .all(|d| d.is_empty())
    );
}

#[test]
fn field_of_view_and_range_limits() {
    let cfg = DetectorConfig {
        mode: DetectorMode::Oracle,
        ..DetectorConfig::default()
    };
    let det = Detector::new(
        &cfg,
        Vocabulary::builtin(),
        vec![
            landmark(1, "chair", 3.0, 44.0),
            landmark(2, "chair", 3.0, 46.0),
            landmark(3, "chair", 4.99, -10.0),
            landmark(4, "chair", 5.01, 10.0),
            landmark(5, "chair", 2.0, 180.0),
        ],
    );
    let mut rng = Stream::new(1, "fov", Purpose::Detector);
    let d = det.detect(&open_field(), &robot(), &mut rng);
    let ids: Vec<u32> = d.iter().filter_map(|x| x.truth).collect();
    // Sorted by bearing: -10° before 44°.
    assert_eq!(ids, [3, 1]);
    // Oracle values are exact.
    assert!((d[1].range_m - 3.0).abs() < 1e-12);
    assert!((d[1].bearing_rad - 44f64.to_radians()).abs() < 1e-12);
    assert_eq!(d[1].label, "chair");
    assert_eq!(d[1].attributes, ["blue", "wooden"]);
}

#[test]
fn walls_and_blocking_objects_occlude() {
    let mut scene = open_field();
    // A wall segment across the line of sight to object 1 (at 3 m straight ahead).
    scene.walls.push(Aabb {
        min: [11.0, 9.5],
        max: [11.1, 10.5],
    });
    // A blocking sofa in front of object 2; a rug (non-blocking) in front of object 3.
    let b2 = 40f64.to_radians();
    let b3 = -40f64.to_radians();
    scene.objects.push((
        10,
        Aabb::centred([10.0 + 1.5 * b2.cos(), 10.0 + 1.5 * b2.sin()], [0.4, 0.4]),
        true,
    ));
    scene.objects.push((
        11,
        Aabb::centred([10.0 + 1.5 * b3.cos(), 10.0 + 1.5 * b3.sin()], [0.4, 0.4]),
        false,
    ));
    // Object 4 is itself a blocking box: it does not hide itself.
    let l4 = landmark(4, "cabinet", 1.0, -25.0);
    scene
        .objects
        .push((4, Aabb::centred(l4.position, [0.3, 0.3]), true));
    let lms = vec![
        landmark(1, "chair", 3.0, 0.0),
        landmark(2, "chair", 3.0, 40.0),
        landmark(3, "chair", 3.0, -40.0),
        l4,
    ];
    let oracle = DetectorConfig {
        mode: DetectorMode::Oracle,
        ..DetectorConfig::default()
    };
    let det = Detector::new(&oracle, Vocabulary::builtin(), lms.clone());
    let mut rng = Stream::new(1, "occ", Purpose::Detector);
    let mut ids: Vec<u32> = det
        .detect(&scene, &robot(), &mut rng)
        .iter()
        .filter_map(|x| x.truth)
        .collect();
    ids.sort();
    assert_eq!(ids, [3, 4]);
    // With occlusion off, everything in view is seen.
    let det = Detector::new(
        &DetectorConfig {
            occlusion: false,
            ..oracle
        },
        Vocabulary::builtin(),
        lms,
    );
    let mut ids: Vec<u32> = det
        .detect(&scene, &robot(), &mut rng)
        .iter()
        .filter_map(|x| x.truth)
        .collect();
    ids.sort();
    assert_eq!(ids, [1, 2, 3, 4]);
}
