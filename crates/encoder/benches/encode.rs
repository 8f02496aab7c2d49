//! `cargo bench -p nlslam-encoder --bench encode`: one phrase per forward, a padded batch of
//! 64 table phrases, and a cached lookup (what association pays per detection once a run's
//! phrases are encoded). Needs the model (`tools/fetch-model.sh`); prints why it skips.

use criterion::{Criterion, criterion_group, criterion_main};
use nlslam_encoder::{BertEncoder, test_model_dir};
use nlslam_language::TextEmbeddings;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let Some(dir) = test_model_dir(false) else {
        return;
    };
    let phrases: Vec<String> = TextEmbeddings::builtin().phrases()[..64].to_vec();
    let one = BertEncoder::load(&dir, 1).unwrap();
    c.bench_function("encode 1 phrase (\"blue chair\")", |b| {
        let p = vec!["blue chair".to_string()];
        b.iter(|| black_box(one.encode(black_box(&p)).unwrap()))
    });
    let batch = BertEncoder::load(&dir, 64).unwrap();
    c.bench_function("encode 64 table phrases, one padded batch", |b| {
        b.iter(|| black_box(batch.encode(black_box(&phrases)).unwrap()))
    });
    let table = TextEmbeddings::from_encoder(Box::new(batch));
    table.precompute(&phrases, 64).unwrap();
    c.bench_function("cached similarity of two encoded phrases", |b| {
        b.iter(|| black_box(table.similarity(black_box(&phrases[3]), black_box(&phrases[9]))))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
