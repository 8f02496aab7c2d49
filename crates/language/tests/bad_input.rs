//! Bad input never panics: a typed error or an empty graph with a warning.

use nlslam_language::{ParseError, ParserConfig, parse, parse_with};
use proptest::prelude::*;

#[test]
fn empty_and_punctuation_only_are_errors() {
    for t in ["", "   ", "\n\n", "...!!!", ",;:?", "—–…"] {
        assert_eq!(parse(t), Err(ParseError::Empty), "{t:?}");
    }
}

#[test]
fn too_long_is_an_error_naming_the_limit() {
    let big = "walk to the chair and ".repeat(100_000 / 22 + 1);
    let e = parse(&big).unwrap_err();
    assert!(matches!(e, ParseError::TooLong { limit: 4096, .. }));
    assert!(e.to_string().contains("max_input_bytes"));
    // a raised limit parses it (and stays fast enough for a test)
    let cfg = ParserConfig {
        max_input_bytes: 200_000,
        ..Default::default()
    };
    let out = parse_with(&big, &cfg).unwrap();
    assert!(!out.graph.landmarks.is_empty());
    out.graph.validate().unwrap();
}

#[test]
fn no_landmark_gives_a_warning() {
    let out = parse("Turn left and keep going.").unwrap();
    assert!(out.graph.landmarks.is_empty());
    assert!(out.warnings.iter().any(|w| w.contains("no landmark")));
    let out = parse("hello world").unwrap();
    assert_eq!(out.graph.waypoints, ["w0"]);
    assert!(out.warnings.iter().any(|w| w.contains("no action")));
}

#[test]
fn unknown_nouns_are_guessed_with_a_warning() {
    let out = parse("Walk to the zorblax.").unwrap();
    assert_eq!(out.graph.landmarks[0].category, "zorblax");
    assert!(out.warnings[0].contains("zorblax"));
    let strict = ParserConfig {
        guess_unknown_nouns: false,
        ..Default::default()
    };
    assert!(
        parse_with("Walk to the zorblax.", &strict)
            .unwrap()
            .graph
            .landmarks
            .is_empty()
    );
}

#[test]
fn regions_can_be_landmarks_when_asked() {
    let cfg = ParserConfig {
        regions_as_landmarks: true,
        ..Default::default()
    };
    let out = parse_with("Walk into the kitchen.", &cfg).unwrap();
    assert_eq!(out.graph.landmarks[0].category, "kitchen");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]
    #[test]
    fn arbitrary_text_never_panics_and_graphs_validate(s in "\\PC{0,300}") {
        if let Ok(out) = parse(&s) {
            prop_assert!(out.graph.validate().is_ok());
        }
    }

    #[test]
    fn word_salad_never_panics(words in proptest::collection::vec(prop_oneof![
        Just("turn"), Just("left"), Just("right"), Just("the"), Just("chair"), Just("and"), Just("until"),
        Just("you"), Just("see"), Just("stop"), Just("at"), Just("between"), Just("door"), Just(","),
        Just("."), Just("it"), Just("second"), Just("of"), Just("end"), Just("past"), Just("with"),
        Just("on"), Just("your"), Just("behind"), Just("when"), Just("reach"), Just("around"), Just("back"),
        Just("blue"), Just("light"), Just("coffee"), Just("table"), Just("into"), Just("kitchen"),
    ], 0..40)) {
        let s = words.join(" ");
        if let Ok(out) = parse(&s) {
            prop_assert!(out.graph.validate().is_ok(), "{}", s);
        }
    }
}
