//! The Rust encoder reproduces the Python reference: every phrase of the compiled-in table
//! (`crates/language/data/text_embeddings.bin`, computed by sentence-transformers from the same
//! weights) within 1e-4 of cosine 1. Needs the model (`tools/fetch-model.sh`); with `CI=true` a
//! missing model fails, locally it skips with a printed reason.

use nlslam_encoder::{BertEncoder, DEFAULT_BATCH, ci, test_model_dir};
use nlslam_language::TextEmbeddings;
use nlslam_language::embeddings::cosine;

#[test]
fn every_table_phrase_within_1e4_cosine_of_the_python_reference() {
    let Some(dir) = test_model_dir(ci()) else {
        return;
    };
    let encoder = BertEncoder::load(&dir, DEFAULT_BATCH).expect("the model loads");
    let table = TextEmbeddings::builtin();
    let phrases: Vec<String> = table.phrases().to_vec();
    assert_eq!(phrases.len(), 1411);
    let vectors = encoder.encode(&phrases).expect("encodes");
    let mut worst = (1.0f64, String::new());
    for (p, v) in phrases.iter().zip(&vectors) {
        assert_eq!(v.len(), 384);
        let c = cosine(v, table.get(p).expect("in the table"));
        if c < worst.0 {
            worst = (c, p.clone());
        }
    }
    println!("worst cosine {:.7} (\"{}\")", worst.0, worst.1);
    assert!(
        worst.0 >= 1.0 - 1e-4,
        "\"{}\": cosine {} to the Python reference",
        worst.1,
        worst.0
    );
}

#[test]
fn what_the_encoder_says_about_words_outside_the_table() {
    let Some(dir) = test_model_dir(ci()) else {
        return;
    };
    let t = TextEmbeddings::from_encoder(Box::new(BertEncoder::load(&dir, 8).unwrap()));
    let s = |a: &str, b: &str| t.similarity(a, b);
    // Figures checked with the Python reference (CRATES.md): garbage can ~ trash can 0.889.
    assert!((s("garbage can", "trash can") - 0.889).abs() < 0.01);
    assert!(s("houseplant", "plant") > s("houseplant", "bathtub"));
    assert!(s("tv monitor", "television") > s("tv monitor", "bathtub"));
    assert!(s("chest of drawers", "dresser") > s("chest of drawers", "toilet"));
    assert_eq!(
        t.embed("garbage can").source,
        nlslam_language::VectorSource::Encoded
    );
    assert!(t.info().checksum.starts_with("sha256:"));
}
