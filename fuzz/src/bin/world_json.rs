//! afl fuzzer for the `world_json` target (`nlslam_fuzz_targets::world_json`).
fn main() {
    afl::fuzz!(|data: &[u8]| nlslam_fuzz_targets::world_json(data));
}
