#!/usr/bin/env python3
"""Where a policy's grasps go: its first close against the scripted expert's, layout by layout.

Reads two evaluation folders of `sinkbench eval` on the same suite, trials and seed (so that
trial k of a task is the same layout in both): the expert's (`--policy scripted`) and the
policy's. For every trial where both close the gripper, it prints
- the end effector's offset at the policy's first close command from the expert's (mm),
  split by whether the trial scored;
- how far and in what direction the policy's reach went, against the expert's;
- at that close, what the policy's own chain says: its gripper pixel and the toy's box centre
  against the renderer's truth, and the gripper-to-toy offset it believes against the true one.

Usage: scripts/grasp_offsets.py EXPERT_RUN POLICY_RUN   (standard library only)
"""
import collections
import csv
import json
import math
import statistics as st
import sys


def load(folder):
    steps = collections.defaultdict(list)
    with open(f"{folder}/steps.jsonl") as f:
        for line in f:
            j = json.loads(line)
            steps[(j["task"], j["trial"])].append(j["record"])
    for recs in steps.values():
        recs.sort(key=lambda r: r["step"])
    with open(f"{folder}/trials.csv") as f:
        scores = {(r["task"], int(r["trial"])): float(r["score"]) for r in csv.DictReader(f)}
    return steps, scores


def first_close(recs):
    return next((r for r in recs if r["action"][6] < 0.5), None)


def centre(b):
    return ((b[0] + b[2]) / 2, (b[1] + b[3]) / 2)


def split(rows, score_of):
    return [("scored", [r for r in rows if score_of(r) > 0]),
            ("scored 0", [r for r in rows if score_of(r) == 0])]


def main(expert_dir, policy_dir):
    expert, _ = load(expert_dir)
    policy, scores = load(policy_dir)
    rows = []
    for key, recs in policy.items():
        if key not in expert:
            continue
        e, p = first_close(expert[key]), first_close(recs)
        if e is None or p is None:
            continue
        start = expert[key][0]["state"]
        rows.append((key, e, p, start))
    print(f"{len(rows)} trials where both close")
    print("\nthe policy's first close against the expert's (end-effector position, mm)")
    for name, sel in split(rows, lambda r: scores[r[0]]):
        if not sel:
            continue
        d = [[1000 * (r[2]["state"][i] - r[1]["state"][i]) for i in range(3)] for r in sel]
        dxy = [math.hypot(v[0], v[1]) for v in d]
        print(f"  {name:9} n={len(sel):3}  horizontal median {st.median(dxy):5.1f}, "
              f"under 10 mm {sum(x < 10 for x in dxy) / len(dxy):.2f}; "
              f"height median {st.median(v[2] for v in d):+5.1f}; "
              f"close step median {st.median(r[2]['step'] for r in sel)} "
              f"(expert {st.median(r[1]['step'] for r in sel)})")
    ratios, angles = [], []
    for _, e, p, s0 in rows:
        de = (e["state"][0] - s0[0], e["state"][1] - s0[1])
        dp = (p["state"][0] - s0[0], p["state"][1] - s0[1])
        if math.hypot(*de) < 0.02:
            continue
        ratios.append(math.hypot(*dp) / math.hypot(*de))
        angles.append(math.degrees(math.atan2(de[0] * dp[1] - de[1] * dp[0],
                                              de[0] * dp[0] + de[1] * dp[1])))
    if len(ratios) >= 2:
        q = st.quantiles(ratios, n=4)
        print(f"\nreach distance against the expert's: median {st.median(ratios):.2f} "
              f"(quartiles {q[0]:.2f}, {q[2]:.2f}); direction off by "
              f"{st.median(abs(a) for a in angles):.1f} degrees (median)")
    chain = []
    for key, _, p, _ in rows:
        recs = policy[key]
        toy = recs[0]["subtask"].replace("reach the ", "")
        truth = next((o for o in p["truth"]["objects"] if o["label"] == toy), None)
        said = p.get("reasoning") or {}
        box = next((o for o in (said.get("visible_objects") or []) if o["name"] == toy), None)
        if truth is None or box is None or not said.get("gripper") or not p["truth"].get("gripper"):
            continue
        tg, pg = p["truth"]["gripper"], said["gripper"][0]
        tc, pc = centre(truth["bbox"]), centre(box["bbox"])
        chain.append((key, math.dist(tg, tc), math.dist(pg, pc), math.dist(pg, tg),
                      math.dist(pc, tc)))
    print(f"\nat the policy's first close, its chain against the truth "
          f"({len(chain)} trials with a box of the toy; pixels of the 256-px frame, medians)")
    for name, sel in split(chain, lambda r: scores[r[0]]):
        if not sel:
            continue
        print(f"  {name:9} n={len(sel):3}  gripper error {st.median(r[3] for r in sel):4.1f}, "
              f"toy-centre error {st.median(r[4] for r in sel):4.1f}; gripper to toy: "
              f"true {st.median(r[1] for r in sel):4.1f}, believed {st.median(r[2] for r in sel):4.1f}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
