//! afl fuzzer for the `ros_map` target (`nlslam_fuzz_targets::ros_map`).
fn main() {
    afl::fuzz!(|data: &[u8]| nlslam_fuzz_targets::ros_map(data));
}
