#!/usr/bin/env python3
"""Write the seed corpora fuzz/seeds/<target>/ from ../shared/data and the repository.

The seeds are small (afl works best on inputs of a few KB): heads of the pose-graph files,
64x64 crops of the ROS maps (PGM and PNG re-encoded here), single episodes, a few instructions.
`fuzz/run.sh` minimises them into fuzz/corpus/<target>/ with `cargo afl cmin`.
Usage: python3 fuzz/seed_corpus.py   (from the repository root)
"""
import json, os, struct, zlib, re, pathlib

ROOT = pathlib.Path(__file__).resolve().parent.parent
DATA = ROOT.parent / "shared" / "data"
OUT = ROOT / "fuzz" / "seeds"


def put(target, name, data):
    d = OUT / target
    d.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    (d / name).write_bytes(data)


def read_pgm(b):
    # P5 header: magic, width, height, maxval, with comments.
    toks, i = [], 0
    while len(toks) < 4:
        while b[i:i + 1].isspace():
            i += 1
        if b[i:i + 1] == b"#":
            while b[i:i + 1] not in (b"\n", b""):
                i += 1
            continue
        j = i
        while not b[j:j + 1].isspace():
            j += 1
        toks.append(b[i:j])
        i = j
    i += 1
    w, h, maxval = int(toks[1]), int(toks[2]), int(toks[3])
    assert toks[0] == b"P5" and maxval < 256
    return w, h, b[i:i + w * h]


def crop(w, h, px, cw, ch, channels=1):
    x0, y0 = max(0, (w - cw) // 2), max(0, (h - ch) // 2)
    cw, ch = min(cw, w), min(ch, h)
    rows = [px[((y0 + y) * w + x0) * channels:((y0 + y) * w + x0 + cw) * channels] for y in range(ch)]
    return cw, ch, rows


def pgm(cw, ch, rows):
    return b"P5\n%d %d\n255\n" % (cw, ch) + b"".join(rows)


def png(cw, ch, rows, colour_type=0):
    def chunk(tag, body):
        return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body))
    raw = b"".join(b"\x00" + r for r in rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", cw, ch, 8, colour_type, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def main():
    # world JSON: two committed worlds and a minimal one.
    for name in ["house_00.json", "house_05.json"]:
        put("world_json", name, (ROOT / "worlds" / name).read_bytes())
    put("world_json", "minimal.json", json.dumps({
        "format": "nlslam-world/1", "name": "tiny",
        "generator": {"kind": "house", "seed": 1, "version": "nlslam-world-gen/1"},
        "obstacles": [[[0, 0], [1, 0], [1, 0.1], [0, 0.1]]], "rooms": [], "doorways": [],
        "objects": [{"id": 0, "category": "chair", "attributes": ["blue"], "position": [2, 2],
                     "yaw_rad": 0.5, "size": [0.5, 0.5], "room": None, "blocking": True}]}))

    # ROS maps: each real YAML with a 64x64 crop of its image (PGM maps also as PNG).
    for yaml in sorted((DATA / "maps").glob("*/*.yaml")):
        text = yaml.read_text()
        m = re.search(r"^image:\s*(\S+)", text, re.M)
        img = (yaml.parent / m.group(1)).read_bytes()
        tag = yaml.parent.name
        if img[:2] == b"P5":
            w, h, px = read_pgm(img)
            cw, ch, rows = crop(w, h, px, 64, 64)
            put("ros_map", f"{tag}.pgm.map", text.encode() + b"\0" + pgm(cw, ch, rows))
            png_text = re.sub(r"^image:.*$", "image: map.png", text, flags=re.M)
            put("ros_map", f"{tag}.png.map", png_text.encode() + b"\0" + png(cw, ch, rows))
        elif len(img) < 30000:
            put("ros_map", f"{tag}.map", text.encode() + b"\0" + img)
    put("ros_map", "trinary_alpha.map", b"image: m.png\nresolution: 0.1\norigin: [0, 0, 0.3]\n"
        b"negate: 1\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: scale\n\0"
        + png(2, 2, [b"\x00\xff\x80\x10\xff\xff\x00\x00", b"\xff\x80\x00\xff\x10\x10\x10\x7f"], 4))

    # pose graphs: the first 40 lines of each file, behind its format selector byte.
    formats = {".g2o": 0, ".toro": 1, ".graph": 2}
    for f in sorted((DATA / "posegraphs").iterdir()):
        if f.suffix not in formats and f.name not in ("victoria_park.txt", "cityTrees10000.txt"):
            continue
        sel = formats.get(f.suffix, 2 if f.name == "victoria_park.txt" else 3)
        head = "".join(f.read_text().splitlines(keepends=True)[:40])
        put("pose_graph", f.name, bytes([sel]) + head.encode())
    put("pose_graph", "isam_landmark.txt", b"\x03EDGE2 0 1 1 0 0 1 0 0 1 0 1\n"
        b"LANDMARK 1 5 2 1 1 0 1\nLANDMARK 0 5 3 1 1 0 1\n")

    # instructions: real R2R / REVERIE lines and generated ones.
    real = []
    for f in ["R2R_val_seen.txt", "REVERIE_val_seen.txt"]:
        real += (DATA / "instructions_real" / f).read_text().splitlines()[:12]
    eps = [json.loads(l) for l in (ROOT / "instructions" / "oc2d.jsonl").read_text().splitlines()[:12]]
    for i, t in enumerate(real + [e["instruction"] for e in eps]):
        put("instruction", f"{i:02}.txt", t)

    # LLM answers: the prompt's worked answers, bare, fenced and with prose.
    prompt = (ROOT / "crates" / "language" / "data" / "llm_prompt.txt").read_text()
    answers = [l[len("Answer: "):] for l in prompt.splitlines() if l.startswith("Answer: ")]
    for i, a in enumerate(answers):
        put("llm_answer", f"{i}.json", a)
    put("llm_answer", "fenced.txt", "Here is the graph:\n```json\n" + answers[0] + "\n```\nDone.")
    put("llm_answer", "prose.txt", "Sure! " + answers[-1] + " Hope this helps.")

    # episode JSON Lines: single episodes and a three-line file.
    smoke = (ROOT / "instructions" / "smoke.jsonl").read_text().splitlines()
    for i in range(3):
        put("episodes_jsonl", f"smoke{i}.jsonl", smoke[i] + "\n")
    put("episodes_jsonl", "three.jsonl", "\n".join(smoke[3:6]) + "\n")

    # run configs: selector 0 JSON file, 1 TOML file, 2 --set lines.
    put("run_config", "file.json", b"\x00" + json.dumps({
        "agent": {"alpha": 2.5, "uncertainty": "covariance"},
        "sim": {"detector": {"fov_deg": 120, "mode": "noisy"}}, "eval": {"max_steps": 300}}).encode())
    put("run_config", "file.toml", b"\x01[agent]\nalpha = 0.5\nsimilarity_threshold = 0.8\n"
        b"[sim.detector]\nfov_deg = 90.0\nmax_range_m = 4.0\n[eval]\nmax_steps = 100\n")
    put("run_config", "sets.txt", b"\x02alpha=1\ndetector=oracle\nsim.odometry.alpha1=0.01\n"
        b"success_distance=1.5\nuncertainty=trace\nmax_steps=50\n")

    # embedding tables: a tiny valid table (dim 4) in the nlslam-embeddings/1 layout.
    phrases = ["chair", "blue chair", "table", "wooden table"]
    vecs = [[1, 0, 0, 0], [0.8, 0.6, 0, 0], [0, 0, 1, 0], [0, 0.3, 0.9, 0.1]]
    names = "\n".join(phrases).encode()
    body = names + b"".join(struct.pack("<4f", *v) for v in vecs)
    put("embeddings", "tiny.bin", b"NLSLAMEM" + struct.pack("<4I", 1, 4, len(phrases), len(names)) + body)
    put("embeddings", "empty.bin", b"NLSLAMEM" + struct.pack("<4I", 1, 8, 0, 0))


if __name__ == "__main__":
    main()
