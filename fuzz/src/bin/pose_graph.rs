//! afl fuzzer for the `pose_graph` target (`nlslam_fuzz_targets::pose_graph`).
fn main() {
    afl::fuzz!(|data: &[u8]| nlslam_fuzz_targets::pose_graph(data));
}
