#!/usr/bin/env python3
"""Mine how people say turns, passes, approaches and stops from the real instructions, and write
the parser's phrase table crates/language/data/phrases.toml (issue 14).

Reads ../shared/data/instructions_real/{R2R,REVERIE}_val_seen.txt. Each line is lower-cased, cut
into clauses at punctuation and at "and" / "then", and the words a clause starts with (after
"then", "first", "now", ...) are matched against one pattern per kind of step, with the verb
left open so that the data says which verbs people use (a verb seen more often turning than
approaching, like "turn", is no approach verb: "turn to the door"):

  turn_left / turn_right  VERB [a|an] [slight|sharp|hard|quick] left|right
  turn_around             VERB [a|an] [full|complete] around|u-turn   (ending the clause)
  pass                    VERB [straight|on|right] past|by
  approach                VERB [up|over|down|on|straight] to|towards|toward
  stop                    VERB [there|here|right|just] at|by|near|next|beside|in|on|when|once
                          where VERB is a word that ends an instruction alone at least 10
                          times ("... and stop.", "Wait."): the data's own stop verbs

VERB is a word that is not a function word (the, your, on, ...). Every phrase seen at least
MIN_COUNT times is written with its count; a phrase claimed by several kinds keeps the one it
was seen under most often. The parser rewrites a phrase of the table to the canonical words of
its kind ("hang a left" -> "turn left", "walk by" -> "pass", "get to" -> "go to", "wait by" ->
"stop by") before reading the clause (`crate::phrases`). Stdlib only:

    python3 tools/mine_phrases.py
"""
import collections
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "..", "shared", "data", "instructions_real")
FILES = ["R2R_val_seen.txt", "REVERIE_val_seen.txt"]
OUT = os.path.join(ROOT, "crates", "language", "data", "phrases.toml")
MIN_COUNT = 2
STOP_VERB_COUNT = 10

FUNCTION = set("""a an the your you to on of at in and or then is are be will should would can
could it this that there here its my our their when once until till after before as if so but
with from for by into onto out up down over past through toward towards left right straight
forward ahead around back first next now finally again just also please slightly another
close closest near start""".split())
LEADERS = {"then", "first", "next", "now", "finally", "and", "please", "again", "lastly"}


def clauses(line):
    line = line.lower().replace("\u2019", "'").replace("'", "")
    for part in re.split(r"[.,;:!?()\"]+", line):
        words = re.findall(r"[a-z][a-z-]*", part)
        cur = []
        for w in words:
            if w in ("and", "then") and cur:
                yield cur
                cur = []
                continue
            cur.append(w)
        if cur:
            yield cur


def main():
    lines = []
    for f in FILES:
        path = os.path.join(DATA, f)
        if not os.path.exists(path):
            print(f"{path}: not found", file=sys.stderr)
            return 2
        with open(path, encoding="utf-8") as fh:
            lines += [l.strip() for l in fh if l.strip()]
    cl = []
    for line in lines:
        for c in clauses(line):
            while c and c[0] in LEADERS:
                c = c[1:]
            if c:
                cl.append(c)
    # the data's stop verbs: the one-word clauses that end an instruction ("... and stop.",
    # "Wait."), seen at least STOP_VERB_COUNT times
    alone = collections.Counter()
    for line in lines:
        last = list(clauses(line))[-1:] if line else []
        if last and len(last[0]) == 1 and last[0][0] not in FUNCTION:
            alone[last[0][0]] += 1
    stop_verbs = {w for w, n in alone.items() if n >= STOP_VERB_COUNT}

    verb = r"(?P<verb>[a-z-]+)"
    patterns = [
        ("turn", re.compile(verb + r"(?P<mid>( a| an)?( slight| sharp| hard| quick)?) (?P<dir>left|right)\b")),
        ("turn_around", re.compile(verb + r"(?P<mid>( a| an)?( full| complete)?) (?P<dir>around|u-turn)$")),
        ("pass", re.compile(verb + r"(?P<mid>( straight| on| right)?) (?P<prep>past|by)\b")),
        ("approach", re.compile(verb + r"(?P<mid>( up| over| down| on| straight)?) (?P<prep>to|towards|toward)\b")),
        ("stop", re.compile(verb + r"(?P<mid>( there| here| right| just)?) (?P<prep>at|by|near|next|beside|in|on|when|once)\b")),
    ]
    counts = collections.defaultdict(collections.Counter)
    for c in cl:
        text = " ".join(c)
        for kind, pat in patterns:
            m = pat.match(text)
            if not m or m.group("verb") in FUNCTION:
                continue
            v, mid = m.group("verb"), m.group("mid")
            if (kind == "stop") != (v in stop_verbs) and kind != "approach":
                continue  # only stop verbs stop; a stop verb neither turns nor passes
            if kind == "approach" and (v in stop_verbs or re.match(r".* (to|towards|toward) (the|your) (left|right)\b", text)):
                continue  # "turn to the left" is a turn, "stop to look" no approach
            if kind == "turn":
                phrase = f"{v}{mid} {{dir}}"
            elif kind == "turn_around":
                phrase = f"{v}{mid} {m.group('dir')}"
            else:
                phrase = f"{v}{mid} {m.group('prep')}"
            counts[phrase][kind] += 1
    # a verb that says "turn" more often than "go to" is not an approach verb ("turn to the door")
    turn_verbs = collections.Counter()
    approach_verbs = collections.Counter()
    for phrase, by_kind in counts.items():
        v = phrase.split(" ")[0]
        turn_verbs[v] += by_kind.get("turn", 0) + by_kind.get("turn_around", 0)
        approach_verbs[v] += by_kind.get("approach", 0)
    for phrase in list(counts):
        v = phrase.split(" ")[0]
        if "approach" in counts[phrase] and turn_verbs[v] > approach_verbs[v]:
            del counts[phrase]["approach"]
            if not counts[phrase]:
                del counts[phrase]
    rows = []
    for phrase, by_kind in counts.items():
        kind, n = by_kind.most_common(1)[0]
        total = sum(by_kind.values())
        if total >= MIN_COUNT:
            rows.append((kind, -total, phrase, total))
    rows.sort()
    with open(OUT, "w", encoding="utf-8") as f:
        f.write("# How people say turns, passes, approaches and stops: mined by tools/mine_phrases.py from\n")
        f.write(f"# ../shared/data/instructions_real/ ({len(lines)} R2R + REVERIE instructions, {len(cl)} clauses).\n")
        f.write(f"# count = clauses starting with the phrase (at least {MIN_COUNT}). Generated: do not edit by hand.\n")
        f.write("# kind: turn ({dir} = left or right), turn_around, pass, approach, stop; the parser rewrites each\n")
        f.write("# phrase to its kind's canonical words (crates/language/src/phrases.rs).\n\n")
        f.write(f"stop_verbs = [{', '.join(repr(v).replace(chr(39), chr(34)) for v in sorted(stop_verbs))}]\n")
        for kind, _, phrase, total in rows:
            f.write(f'\n[[phrase]]\nwords = "{phrase}"\nkind = "{kind}"\ncount = {total}\n')
    print(f"{len(rows)} phrases from {len(cl)} clauses -> {OUT}")
    for kind, _, phrase, total in rows:
        print(f"  {kind:12} {total:4}  {phrase}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
