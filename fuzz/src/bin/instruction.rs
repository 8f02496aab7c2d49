//! afl fuzzer for the `instruction` target (`nlslam_fuzz_targets::instruction`).
fn main() {
    afl::fuzz!(|data: &[u8]| nlslam_fuzz_targets::instruction(data));
}
