//! afl fuzzer for the `run_config` target (`nlslam_fuzz_targets::run_config`).
fn main() {
    afl::fuzz!(|data: &[u8]| nlslam_fuzz_targets::run_config(data));
}
