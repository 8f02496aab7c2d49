#!/usr/bin/env python3
"""Episode files for the paraphrase set (instructions/paraphrase/README.md).

For one half of the set (`dev` or `heldout`) writes two episode files with the same episodes of
instructions/oc2d.jsonl, in oc2d order:

  OUT/HALF_templated.jsonl    the episodes as generated (the generator's instruction)
  OUT/HALF_paraphrased.jsonl  the same records with `instruction` replaced by the paraphrase

Everything else (world, start, goal, reference path, gold graph) is byte-for-byte the oc2d record,
so a run's random streams (keyed by run seed and episode id) are the same in both files. Stdlib only.

    python3 tools/paraphrase_episodes.py --half heldout --out /tmp/para
    nlslam eval --episodes /tmp/para/heldout_paraphrased.jsonl --worlds worlds --method nlslam ...
"""
import argparse
import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--half", choices=["dev", "heldout"], required=True)
    ap.add_argument("--out", required=True, help="output folder (created)")
    args = ap.parse_args()

    para_path = os.path.join(ROOT, "instructions", "paraphrase", f"{args.half}.jsonl")
    para = {}
    with open(para_path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            try:
                rec = json.loads(line)
                pid, text = rec["id"], rec["instruction"]
            except (ValueError, KeyError, TypeError) as e:
                print(f"{para_path}:{n}: not an {{id, instruction}} record: {e}", file=sys.stderr)
                return 2
            if pid in para:
                print(f"{para_path}:{n}: duplicate id {pid}", file=sys.stderr)
                return 2
            para[pid] = text

    os.makedirs(args.out, exist_ok=True)
    tmpl_path = os.path.join(args.out, f"{args.half}_templated.jsonl")
    para_out = os.path.join(args.out, f"{args.half}_paraphrased.jsonl")
    found = 0
    with open(os.path.join(ROOT, "instructions", "oc2d.jsonl"), encoding="utf-8") as src, \
            open(tmpl_path, "w", encoding="utf-8") as t, open(para_out, "w", encoding="utf-8") as p:
        for line in src:
            ep = json.loads(line)
            if ep["id"] not in para:
                continue
            found += 1
            t.write(line if line.endswith("\n") else line + "\n")
            ep["instruction"] = para[ep["id"]]
            p.write(json.dumps(ep, separators=(",", ":"), ensure_ascii=False) + "\n")
    if found != len(para):
        print(f"{para_path}: {len(para) - found} id(s) not in instructions/oc2d.jsonl", file=sys.stderr)
        return 2
    print(f"{found} episodes: {tmpl_path}, {para_out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
