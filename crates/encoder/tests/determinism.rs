//! A phrase's vector is bit-identical alone, inside padded batches of any size and order, and
//! for any number of encoder threads (candle's matrix products take their thread count from
//! `RAYON_NUM_THREADS`, read at each call, and run on the calling rayon pool). One test in its
//! own binary, because it sets that environment variable.

use nlslam_encoder::{BertEncoder, ci, test_model_dir, vector_bits as bits};

#[test]
fn vectors_are_bit_identical_alone_in_batches_and_across_threads() {
    let Some(dir) = test_model_dir(ci()) else {
        return;
    };
    let phrases: Vec<String> = [
        "chair",
        "blue chair",
        "large black leather armchair",
        "the garbage can next to the fridge",
        "tv monitor",
        "chest of drawers",
        "potted plant",
        "a",
        "walk past the small wooden coffee table and stop by the window",
        "washing machine",
        "refrigerator",
        "red",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let alone_encoder = BertEncoder::load(&dir, 1).unwrap();
    let alone = bits(&alone_encoder.encode(&phrases).unwrap());
    for batch in [2, 5, 64] {
        let e = BertEncoder::load(&dir, batch).unwrap();
        assert_eq!(bits(&e.encode(&phrases).unwrap()), alone, "batch {batch}");
        let mut reversed = phrases.clone();
        reversed.reverse();
        let mut back = bits(&e.encode(&reversed).unwrap());
        back.reverse();
        assert_eq!(back, alone, "batch {batch}, reversed");
    }
    let e = BertEncoder::load(&dir, 64).unwrap();
    for threads in [1usize, 2, 3] {
        // SAFETY: this binary's only test; no other thread reads the environment meanwhile.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", threads.to_string()) };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let got = pool.install(|| bits(&e.encode(&phrases).unwrap()));
        assert_eq!(got, alone, "{threads} threads");
    }
}
