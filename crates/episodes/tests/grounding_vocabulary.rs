//! The labels the parser grounds nouns to (`crates/language/data/grounding_vocabulary.txt`) are
//! the categories of the world vocabulary, which the detector reports.

#[test]
fn grounding_labels_are_the_world_categories() {
    let world: Vec<String> = nlslam_world::Vocabulary::builtin()
        .categories
        .iter()
        .map(|c| c.name.clone())
        .collect();
    assert_eq!(
        nlslam_language::grounding::default_labels(),
        world.as_slice()
    );
}
