//! The run's parser grounds instruction nouns with the run's sentence encoder to the run's
//! detector label set (`sim.detector.labels`): under `hm3d` the instruction's "sofa" becomes
//! the detector's `couch` by text features alone, and a phrase outside the compiled-in table
//! ("garbage can") is grounded by its own vector, not through its head word. Needs the model
//! (`tools/fetch-model.sh`): with `CI=true` a missing model fails, locally the test skips.

use nlslam_eval::{RunConfig, TextConfig};
use nlslam_eval::{detector_vocabulary, run_parser};
use nlslam_language::grounding::{Grounding, ground};

fn config(labels: nlslam_sim::LabelSet, model: &std::path::Path) -> RunConfig {
    let mut c = RunConfig {
        text: TextConfig {
            encoder: nlslam_encoder::EncoderChoice::Model,
            model: model.display().to_string(),
            cache_dir: String::new(),
            ..TextConfig::default()
        },
        ..RunConfig::default()
    };
    c.sim.detector.labels = labels;
    c
}

#[test]
fn nouns_are_grounded_to_the_runs_detector_labels_by_the_runs_encoder() {
    let Some(model) = nlslam_encoder::test_model_dir(nlslam_encoder::ci()) else {
        return;
    };
    let hm3d = config(nlslam_sim::LabelSet::Hm3d, &model);
    let world = config(nlslam_sim::LabelSet::World, &model);
    let text = hm3d.text.load().unwrap().embeddings;
    assert!(text.has_encoder());

    // The detector's vocabulary: the world's 55 categories under the HM3D names, each once.
    let labels = detector_vocabulary(&hm3d);
    assert!(labels.iter().any(|l| l == "tv_monitor"));
    assert!(!labels.iter().any(|l| l == "television"));
    assert_eq!(detector_vocabulary(&world).len(), 55);

    let category = |c: &RunConfig, noun: &str| {
        let l = detector_vocabulary(c);
        ground(noun, &c.language.grounding, &l, &text)
            .category(noun)
            .to_string()
    };
    // the world's words to the HM3D detector's
    for (said, label) in [
        ("sofa", "couch"),
        ("television", "tv_monitor"),
        ("wardrobe", "closet"),
        ("bookcase", "bookshelf"),
        ("trash can", "trashcan"),
        ("shelf", "shelving"),
        ("desk", "computer desk"),
        ("tv", "tv_monitor"),
    ] {
        assert_eq!(category(&hm3d, said), label, "{said} under hm3d");
    }
    // everyday words to the world's labels, by the encoder's own vectors
    for (said, label) in [
        ("garbage can", "trash can"),
        ("couch", "sofa"),
        ("fridge", "refrigerator"),
        ("closet", "wardrobe"),
    ] {
        assert_eq!(category(&world, said), label, "{said} under world");
    }
    let wl = detector_vocabulary(&world);
    assert!(matches!(
        ground("garbage can", &world.language.grounding, &wl, &text),
        Grounding::Nearest {
            via_head: false,
            ..
        }
    ));
    // near-ties and unrelated nouns stay as written (association compares them at run time)
    for n in ["dresser", "pillow", "window", "destination"] {
        assert_eq!(category(&hm3d, n), n, "{n} under hm3d");
    }

    // The run's parser: same grounding, the phrase as written kept beside the category.
    let parser = run_parser(&hm3d, text.clone());
    let out = parser
        .parse("Walk past the red sofa, turn left and stop at the television.")
        .unwrap();
    let got: Vec<(&str, &str)> = out
        .graph
        .landmarks
        .iter()
        .map(|l| (l.phrase.as_str(), l.category.as_str()))
        .collect();
    assert_eq!(got, [("red sofa", "couch"), ("television", "tv_monitor")]);
    assert!(
        out.warnings
            .iter()
            .any(|w| w.contains("\"sofa\" grounded to \"couch\"")),
        "{:?}",
        out.warnings
    );
    // `language.grounding.labels` replaces the detector's list
    let mut own = hm3d.clone();
    own.language.grounding.labels = vec!["settee".into(), "tv".into()];
    let p = run_parser(&own, text);
    assert_eq!(p.labels(), ["settee", "tv"]);
}
