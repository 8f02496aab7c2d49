//! Runs with the real sentence encoder (`text.encoder = model`): byte-identical
//! `episodes.jsonl` across `--threads` (each phrase encoded once per run, up front in batches or
//! alone on first use, with the same vector either way) and with the vector cache cold, warm or
//! off (`text.cache_dir`), and `run.json` / `metrics.json` name the encoder. Needs the model (`tools/fetch-model.sh`): with `CI=true` a missing model fails,
//! locally the test skips with a printed reason.

use nlslam_eval::{Run, RunConfig, RunRequest, TextConfig, evaluate_together, method_with_text};

mod common;
use common::{read, smoke_set};

#[test]
fn encoder_runs_are_byte_identical_across_threads_and_caches_and_say_which_encoder() {
    let Some(model) = nlslam_encoder::test_model_dir(nlslam_encoder::ci()) else {
        return;
    };
    let (episodes, worlds) = smoke_set();
    let config = RunConfig {
        text: TextConfig {
            encoder: nlslam_encoder::EncoderChoice::Model,
            model: model.display().to_string(),
            ..TextConfig::default()
        },
        ..RunConfig::default()
    };
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("vectors");
    let methods = ["nlslam", "objectnav", "planner"];
    let mut outputs = Vec::new();
    // (threads, vector cache): 1 thread without a cache; 2 threads with a cold cache, which it
    // fills; 2 threads again with that cache warm.
    for (run, threads, cache_dir) in [
        ("a", 1usize, String::new()),
        ("b", 2, cache.display().to_string()),
        ("c", 2, cache.display().to_string()),
    ] {
        let config = RunConfig {
            text: TextConfig {
                cache_dir,
                ..config.text.clone()
            },
            ..config.clone()
        };
        // A fresh encoder per invocation: nothing is shared between the runs but the files.
        let text = config.text.load().unwrap().embeddings;
        assert!(text.has_encoder());
        let requests: Vec<RunRequest> = methods
            .iter()
            .map(|m| RunRequest {
                episodes_file: episodes.clone(),
                method: m.to_string(),
                seed: 0,
                threads,
                out: tmp.path().join(format!("{m}-{run}")),
                shard: None,
                limit: Some(6),
                repair: false,
                tum: None,
            })
            .collect();
        let built: Vec<_> = methods
            .iter()
            .map(|m| method_with_text(m, &config, text.clone()).unwrap())
            .collect();
        let runs: Vec<Run<'_>> = requests
            .iter()
            .zip(&built)
            .map(|(request, m)| Run {
                request,
                config: &config,
                method: m.as_ref(),
            })
            .collect();
        let reports = evaluate_together(&runs, &worlds, &|_, _| {}).unwrap();
        let stats = text.encoder_stats();
        assert!(stats.precomputed > 50, "{stats:?}");
        let note = text.flush_encoder();
        match run {
            "a" => assert_eq!(note, None),
            "b" => assert!(
                note.as_deref().unwrap().contains(" 0 phrases read"),
                "{note:?}"
            ),
            _ => assert!(note.as_deref().unwrap().contains(", 0 new"), "{note:?}"),
        }
        for r in &reports {
            let e = r.metrics.text_encoder.as_ref().expect("recorded");
            assert_eq!(e.kind, "model");
            assert_eq!(e.checksum, text.info().checksum);
        }
        outputs.push(
            methods
                .iter()
                .map(|m| {
                    let dir = tmp.path().join(format!("{m}-{run}"));
                    let run = read(&dir.join("run.json"));
                    assert!(run.contains("\"text_encoder\""), "{run}");
                    (read(&dir.join("episodes.jsonl")), run)
                })
                .collect::<Vec<_>>(),
        );
    }
    for (m, (a, b)) in methods.iter().zip(outputs[0].iter().zip(&outputs[1])) {
        assert_eq!(a.0, b.0, "{m}: episodes.jsonl, threads 1 vs 2");
        assert_eq!(a.0.lines().count(), 6);
    }
    // run.json records the config, whose text.cache_dir differs between a and b
    for (m, (b, c)) in methods.iter().zip(outputs[1].iter().zip(&outputs[2])) {
        assert_eq!(b.0, c.0, "{m}: episodes.jsonl, cache cold vs warm");
        assert_eq!(b.1, c.1, "{m}: run.json, cache cold vs warm");
    }
}
