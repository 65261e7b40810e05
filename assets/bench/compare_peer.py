#!/usr/bin/env python3
"""Side by side, in one run: OptiWorld's planner (`optiworld bench --timing`) and the
NumPy/SciPy/scikit-image peer (its ref_planner.py given with --peer PATH) on the same
scenes and grid resolution. Prints one Markdown table with per-scene medians and ratios.

usage: compare_peer.py [--optiworld BIN] --peer ref_planner.py [--n 96] [--runs 3] SCENE...

For each scene the peer gets the object and a hazard by name and the goal and up vector
of the project's own plan (plan.json), so both solve the same problem on the same grid
size. Needs numpy, scipy, scikit-image, opencv-python-headless (< 5), pillow.
"""
import argparse, json, os, statistics, subprocess, sys, tempfile

ap = argparse.ArgumentParser()
ap.add_argument("scenes", nargs="+")
ap.add_argument("--optiworld", default="target/release/optiworld")
ap.add_argument("--peer", required=True, help="the peer's ref_planner.py")
ap.add_argument("--n", type=int, default=96)
ap.add_argument("--runs", type=int, default=3)
ap.add_argument("--repeats", type=int, default=20)
a = ap.parse_args()


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stderr}")
    return r.stdout


with tempfile.TemporaryDirectory() as tmp:
    run([a.optiworld, "bench", *a.scenes, "--timing", "--resolutions", str(a.n),
         "--repeats", str(a.repeats), "--out", tmp])
    ours = {os.path.normpath(r["folder"]): r for r in json.load(open(os.path.join(tmp, "timing.json")))}
    rows = []
    for scene in a.scenes:
        info = json.loads(run([a.optiworld, "inspect", scene, "--json"]))
        plan_path = os.path.join(tmp, "plan.json")
        run([a.optiworld, "plan", scene, "--out", plan_path])
        plan = json.load(open(plan_path))
        labels = {l["id"]: l for l in info["labels"]}
        obj = labels[plan["object"]]["name"]
        hazards = sorted((l for l in info["labels"] if l["role"] == "safety_hazard"), key=lambda l: -l["risk"])
        if not hazards:
            print(f"{scene}: no hazard label, skipped", file=sys.stderr)
            continue
        fmt = lambda v: ",".join(f"{x:.6f}" for x in v)
        peer = []
        for _ in range(a.runs):
            cmd = [sys.executable, a.peer, scene, "--object", obj, "--hazard", hazards[0]["name"],
                   "--goal=" + fmt(plan["goal"]), "--up=" + fmt(plan["up"]), "--n", str(a.n)]
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                # The peer's half-height body model can block goals the project reaches.
                print(f"{scene}: the peer failed, skipped: {r.stderr.strip().splitlines()[-1]}", file=sys.stderr)
                break
            peer.append(json.loads(r.stdout.strip().splitlines()[-1]))
        if len(peer) < a.runs:
            continue
        med = lambda k: statistics.median(p["ms"][k] for p in peer)
        o = ours[os.path.normpath(scene)]
        peer_voxels = peer[0]["dims"][0] * peer[0]["dims"][1] * peer[0]["dims"][2]
        rows.append((info["name"], o, {k: med(k) for k in ("world", "seed", "refine", "replan")}, peer_voxels))
    # "world": ours is a fresh build with the point-map filters (depth-edge, outlier and
    # smoothing passes over the image, which the peer does not have); "rebuild" reuses
    # them (what the editor does after a goal click or a hazard stroke) and is the same
    # work as the peer's world: voxelise, C-space, distance transforms.
    print(f"| scene ({a.n}³) | voxels ours / peer | world ms ours / peer | × | rebuild ms ours / peer | × "
          f"| seed ms ours / peer | × | re-plan ms ours / peer | × |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    ratios = {"world": [], "rebuild": [], "seed": [], "replan": []}
    for name, o, p, pv in rows:
        r_w = p["world"] / o["world_build_ms_p50"]
        r_b = p["world"] / o["rebuild_ms_p50"]
        r_s = p["seed"] / o["seed_ms_p50"]
        r_r = p["replan"] / o["replan_ms_p50"]
        for k, r in (("world", r_w), ("rebuild", r_b), ("seed", r_s), ("replan", r_r)):
            ratios[k].append(r)
        print(f"| {name} | {o['voxels']} / {pv} | {o['world_build_ms_p50']:.1f} / {p['world']:.1f} | {r_w:.1f} | "
              f"{o['rebuild_ms_p50']:.1f} / {p['world']:.1f} | {r_b:.1f} | "
              f"{o['seed_ms_p50']:.1f} / {p['seed']:.1f} | {r_s:.1f} | "
              f"{o['replan_ms_p50']:.1f} / {p['replan']:.0f} | {r_r:.0f} |")
    if rows:
        g = lambda v: statistics.geometric_mean(v)
        print(f"| geometric mean | | | {g(ratios['world']):.1f} | | {g(ratios['rebuild']):.1f} | | "
              f"{g(ratios['seed']):.1f} | | {g(ratios['replan']):.0f} |")
