//! `text.encoder` / `text.model`: what loads, what is refused, what is said.

use nlslam_encoder::{EncoderChoice, EncoderError, TextConfig, ci, test_model_dir};

fn config(encoder: EncoderChoice, model: &str) -> TextConfig {
    TextConfig {
        encoder,
        model: model.into(),
        ..TextConfig::default()
    }
}

#[test]
fn without_the_model_auto_uses_the_table_and_says_so_and_model_refuses() {
    let missing = "/nonexistent/nlslam-model";
    let l = config(EncoderChoice::Auto, missing).load().unwrap();
    assert_eq!(l.embeddings.info().kind, "builtin-table");
    assert!(l.warning.unwrap().contains("/nonexistent/nlslam-model"));
    let e = config(EncoderChoice::Model, missing).load().unwrap_err();
    assert!(matches!(e, EncoderError::Missing { .. }), "{e}");
    assert!(
        e.to_string()
            .starts_with("text.model: /nonexistent/nlslam-model")
    );
    let l = config(EncoderChoice::Table, missing).load().unwrap();
    assert!(l.warning.is_none() && !l.embeddings.has_encoder());
    let bad = TextConfig {
        batch: 0,
        ..TextConfig::default()
    };
    assert!(
        bad.load()
            .unwrap_err()
            .to_string()
            .starts_with("text.batch")
    );
}

#[test]
fn a_table_file_loads_as_the_run_table() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("clip.bin");
    let t = nlslam_language::TextEmbeddings::from_vectors(&[
        ("chair", vec![1.0, 0.0]),
        ("sofa", vec![0.6, 0.8]),
    ])
    .unwrap();
    std::fs::write(&path, t.to_bytes()).unwrap();
    let l = config(EncoderChoice::Model, path.to_str().unwrap())
        .load()
        .unwrap();
    assert_eq!(l.embeddings.info().kind, "table-file");
    assert!((l.embeddings.similarity("chair", "sofa") - 0.6).abs() < 1e-6);
    std::fs::write(&path, b"NLSLAMEM garbage").unwrap();
    let e = config(EncoderChoice::Auto, path.to_str().unwrap())
        .load()
        .unwrap_err();
    assert!(e.to_string().contains("clip.bin"), "{e}");
}

#[test]
fn a_model_folder_whose_files_do_not_match_its_sums_is_refused() {
    let Some(model) = test_model_dir(ci()) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    for f in nlslam_encoder::checksum::MODEL_FILES {
        let to = dir.path().join(f);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::os::unix::fs::symlink(model.join(f), &to).unwrap();
    }
    let sums = format!("{}  tokenizer.json\n", "0".repeat(64));
    std::fs::write(dir.path().join("SHA256SUMS"), sums).unwrap();
    let e = config(EncoderChoice::Model, dir.path().to_str().unwrap())
        .load()
        .unwrap_err();
    assert!(
        matches!(e, EncoderError::Checksum { .. }) && e.to_string().contains("tokenizer.json"),
        "{e}"
    );
    // The same files without the bad SHA256SUMS load, and say which model made the vectors.
    std::fs::remove_file(dir.path().join("SHA256SUMS")).unwrap();
    let l = config(EncoderChoice::Auto, dir.path().to_str().unwrap())
        .load()
        .unwrap();
    assert_eq!(l.embeddings.info().kind, "model");
    let files = nlslam_encoder::checksum::ModelFiles::read(dir.path()).unwrap();
    assert!(files.is_minilm());
    assert_eq!(l.embeddings.info().checksum, files.checksum());
}

#[test]
fn a_model_whose_config_asks_for_an_unsupported_architecture_is_refused_naming_the_field() {
    let Some(model) = test_model_dir(ci()) else {
        return;
    };
    let original: serde_json::Value =
        serde_json::from_slice(&std::fs::read(model.join("config.json")).unwrap()).unwrap();
    for (field, value, says) in [
        (
            "hidden_act",
            serde_json::json!("swish"),
            "hidden_act \"swish\"",
        ),
        (
            "position_embedding_type",
            serde_json::json!("relative_key"),
            "position_embedding_type \"relative_key\"",
        ),
        (
            "num_attention_heads",
            serde_json::json!(7),
            "num_attention_heads 7",
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        for f in nlslam_encoder::checksum::MODEL_FILES {
            let to = dir.path().join(f);
            std::fs::create_dir_all(to.parent().unwrap()).unwrap();
            if f != "config.json" {
                std::os::unix::fs::symlink(model.join(f), &to).unwrap();
            }
        }
        let mut edited = original.clone();
        edited[field] = value;
        std::fs::write(dir.path().join("config.json"), edited.to_string()).unwrap();
        let e = config(EncoderChoice::Model, dir.path().to_str().unwrap())
            .load()
            .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("config.json") && msg.contains(says) && !msg.contains('\n'),
            "{field}: {msg}"
        );
    }
}
