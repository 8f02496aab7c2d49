//! Parse time on the real R2R / REVERIE instructions, and similarity lookups.
//!
//! `cargo bench -p nlslam-language --bench parse`. Besides criterion's groups it prints the
//! median per-instruction parse time over all real lines (the target: ≤ 100 µs), and,
//! as a same-run baseline, the time to merely tokenise the same lines into lower-case words.

use criterion::{Criterion, criterion_group, criterion_main};
use nlslam_language::{TextEmbeddings, parse};
use std::hint::black_box;
use std::time::Instant;

fn real_lines() -> Vec<String> {
    let dir = nlslam_shared_data::path("instructions_real");
    let mut out = Vec::new();
    for f in ["R2R_val_seen.txt", "REVERIE_val_seen.txt"] {
        let text = std::fs::read_to_string(dir.join(f)).expect("real instructions");
        out.extend(text.lines().map(str::to_string));
    }
    out
}

fn baseline_tokenise(s: &str) -> usize {
    s.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(|w| w.to_lowercase().len())
        .sum()
}

fn median_us(lines: &[String], f: impl Fn(&str)) -> f64 {
    let mut times: Vec<f64> = lines
        .iter()
        .map(|l| {
            let t = Instant::now();
            for _ in 0..5 {
                f(l);
            }
            t.elapsed().as_secs_f64() * 1e6 / 5.0
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn bench(c: &mut Criterion) {
    let lines = real_lines();
    let _ = parse("warm up the lexicon");
    let _ = TextEmbeddings::builtin();
    let parse_med = median_us(&lines, |l| {
        black_box(parse(black_box(l)).ok());
    });
    let base_med = median_us(&lines, |l| {
        black_box(baseline_tokenise(black_box(l)));
    });
    eprintln!(
        "median per instruction over {} real lines: parse {parse_med:.1} us, tokenise-only baseline {base_med:.2} us (ratio {:.0}x)",
        lines.len(),
        parse_med / base_med
    );
    c.bench_function("parse_all_real_instructions", |b| {
        b.iter(|| {
            for l in &lines {
                black_box(parse(black_box(l)).ok());
            }
        })
    });
    c.bench_function("parse_paper_example", |b| {
        b.iter(|| {
            parse(black_box(
                "Go forward to the piano. Turn right. Stop at the table.",
            ))
        })
    });
    let emb = TextEmbeddings::builtin();
    c.bench_function("similarity_exact", |b| {
        b.iter(|| emb.similarity(black_box("blue chair"), black_box("armchair")))
    });
    c.bench_function("similarity_composed", |b| {
        b.iter(|| {
            emb.similarity(
                black_box("small blue wooden chair"),
                black_box("large red armchair"),
            )
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
