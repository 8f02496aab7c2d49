//! afl fuzzer for the `llm_answer` target (`nlslam_fuzz_targets::llm_answer`).
fn main() {
    afl::fuzz!(|data: &[u8]| nlslam_fuzz_targets::llm_answer(data));
}
