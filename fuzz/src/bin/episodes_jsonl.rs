//! afl fuzzer for the `episodes_jsonl` target (`nlslam_fuzz_targets::episodes_jsonl`).
fn main() {
    afl::fuzz!(|data: &[u8]| nlslam_fuzz_targets::episodes_jsonl(data));
}
