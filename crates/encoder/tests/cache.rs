//! The on-disk vector cache (`text.cache_dir`): a warm cache gives every phrase the model's
//! vector bit for bit without running the model on it; a damaged file, or one made by other
//! code, is ignored with a warning and rewritten; two runs flushing at once leave a valid file.
//! Needs the model (`tools/fetch-model.sh`): with `CI=true` a missing model fails, locally the
//! test skips with a printed reason.

use nlslam_encoder::{BertEncoder, CachedEncoder, ci, test_model_dir, vector_bits as bits};
use nlslam_language::PhraseEncoder;

fn phrases(words: &[&str]) -> Vec<String> {
    words.iter().map(|w| w.to_string()).collect()
}

#[test]
fn a_warm_cache_answers_with_the_models_own_bits() {
    let Some(dir) = test_model_dir(ci()) else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let words = phrases(&["garbage can", "blue wooden chair", "tv stand", "closet"]);
    let plain = BertEncoder::load(&dir, 8).unwrap().encode(&words).unwrap();

    let cold = CachedEncoder::new(BertEncoder::load(&dir, 8).unwrap(), tmp.path());
    assert_eq!(cold.stored(), 0);
    assert_eq!(
        bits(&PhraseEncoder::encode(&cold, &words).unwrap()),
        bits(&plain)
    );
    let line = cold.flush();
    assert!(line.contains("0 phrases read, 4 new"), "{line}");
    assert!(cold.file().is_file());

    let warm = CachedEncoder::new(BertEncoder::load(&dir, 8).unwrap(), tmp.path());
    // the four phrases and the probes
    assert_eq!(warm.stored(), 4 + nlslam_encoder::cache::PROBES.len());
    assert_eq!(
        bits(&PhraseEncoder::encode(&warm, &words).unwrap()),
        bits(&plain)
    );
    let line = warm.flush();
    assert!(line.contains("4 phrases read, 0 new"), "{line}");
}

#[test]
fn a_damaged_or_foreign_file_is_ignored_and_rewritten() {
    let Some(dir) = test_model_dir(ci()) else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let words = phrases(&["red sofa"]);
    let first = CachedEncoder::new(BertEncoder::load(&dir, 8).unwrap(), tmp.path());
    PhraseEncoder::encode(&first, &words).unwrap();
    first.flush();
    let file = first.file().to_path_buf();
    let good = std::fs::read(&file).unwrap();

    // torn file
    std::fs::write(&file, &good[..good.len() / 2]).unwrap();
    let torn = CachedEncoder::new(BertEncoder::load(&dir, 8).unwrap(), tmp.path());
    assert_eq!(torn.stored(), 0);
    PhraseEncoder::encode(&torn, &words).unwrap();
    let line = torn.flush();
    assert!(
        line.contains("truncated") && line.contains("ignored"),
        "{line}"
    );
    assert_eq!(std::fs::read(&file).unwrap(), good, "rewritten whole");

    // a file whose probe vectors another implementation made: one bit flipped in the last
    // entry, which is the probe "tv monitor" (entries are in phrase order)
    let mut foreign = good.clone();
    let n = foreign.len();
    foreign[n - 1] ^= 1;
    std::fs::write(&file, &foreign).unwrap();
    let other = CachedEncoder::new(BertEncoder::load(&dir, 8).unwrap(), tmp.path());
    assert_eq!(other.stored(), 0);
    let line = other.flush();
    assert!(
        line.contains("other code") && line.contains("tv monitor"),
        "{line}"
    );
    // rewritten with what this model can vouch for: its probes (the foreign "red sofa" is gone)
    let again = CachedEncoder::new(BertEncoder::load(&dir, 8).unwrap(), tmp.path());
    assert_eq!(again.stored(), nlslam_encoder::cache::PROBES.len());
}

#[test]
fn runs_flushing_at_once_leave_a_valid_file() {
    let Some(dir) = test_model_dir(ci()) else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let sets = [
        phrases(&["chair", "red chair", "green chair"]),
        phrases(&["table", "oak table", "glass table"]),
    ];
    let encoders: Vec<CachedEncoder> = sets
        .iter()
        .map(|s| {
            let e = CachedEncoder::new(BertEncoder::load(&dir, 8).unwrap(), tmp.path());
            PhraseEncoder::encode(&e, s).unwrap();
            e
        })
        .collect();
    std::thread::scope(|scope| {
        for e in &encoders {
            scope.spawn(move || {
                for _ in 0..5 {
                    e.flush();
                }
            });
        }
    });
    // whatever interleaving: a valid file holding at least one run's phrases and the probes
    let after = CachedEncoder::new(BertEncoder::load(&dir, 8).unwrap(), tmp.path());
    assert!(
        after.stored() >= 3 + nlslam_encoder::cache::PROBES.len() - 1,
        "{}",
        after.flush()
    );
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}
