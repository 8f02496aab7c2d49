//! Regression (issue 14): "the garbage can" was parsed as the region *garage* (spelling
//! correction at edit distance 1 turned the real word "garbage" into "garage"), so the landmark
//! vanished. Now "garbage" is an English word the correction leaves alone, "garbage can" is a
//! noun, and it is grounded to the detector's label "trash can".

use nlslam_language::lexicon::Lexicon;
use nlslam_language::parse;

#[test]
fn garbage_is_not_corrected_to_garage() {
    assert_eq!(Lexicon::builtin().correct_typo("garbage"), None);
    let out = parse("Turn right and stop beside the grey garbage can.").unwrap();
    let g = &out.graph;
    assert_eq!(g.landmarks.len(), 1, "{g:?}");
    assert_eq!(g.landmarks[0].phrase, "grey garbage can");
    assert_eq!(g.landmarks[0].category, "trash can");
    assert_eq!(g.landmarks[0].attributes, ["grey"]);
    assert!(
        out.warnings.iter().all(|w| !w.contains("garage")),
        "{:?}",
        out.warnings
    );
}

#[test]
fn a_real_typo_is_still_corrected() {
    let out = parse("Walk past the fireplce and stop at the sofa.").unwrap();
    assert_eq!(out.graph.landmarks[0].category, "fireplace");
}
