//! afl fuzzer for the `embeddings` target (`nlslam_fuzz_targets::embeddings`).
fn main() {
    afl::fuzz!(|data: &[u8]| nlslam_fuzz_targets::embeddings(data));
}
