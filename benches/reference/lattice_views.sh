#!/bin/bash
# Marschner–Lobb 41³ sampled on CC, BCC and FCC at ρ1 (about 66 k samples each), rendered
# from 14 directions (the 6 axes and the 8 cube diagonals) at 256², one row per view, then
# each lattice's view-mean normal error and its ratio to CC, over all views and over the
# five that look down on the signal's rings (the others see mostly the box's flat faces):
# `cargo build --release && benches/reference/lattice_views.sh`
BIN="$(cd "$(dirname "$0")/../.." && pwd)/target/release/latticeray"
cd "$(mktemp -d)"
for d in 1,0,0 -1,0,0 0,1,0 0,-1,0 0,0,1 0,0,-1 1,1,1 1,1,-1 1,-1,1 1,-1,-1 -1,1,1 -1,1,-1 -1,-1,1 -1,-1,-1; do
  for l in cc bcc fcc; do
    python3 - "$d" "$l" > scene.json <<'P'
import json, math, sys
d = [float(v) for v in sys.argv[1].split(",")]
n = math.sqrt(sum(v * v for v in d))
eye = [20 + 110 * v / n for v in d]
up = [0, 1, 0] if abs(d[2]) > 0.9 * n else [0, 0, 1]
print(json.dumps({
    "volume": {"synthetic": {"kind": "marschner_lobb", "size": [41, 41, 41]}},
    "lattice": {"kind": sys.argv[2], "density": 1}, "surface": {"estimator": "gradient"},
    "camera": {"eye": eye, "target": [20, 20, 20], "up": up},
    "image": {"width": 256, "height": 256}, "outputs": ["color", "errors"]}))
P
    $BIN render scene.json --out out > /dev/null 2> err.txt || { echo "view $d $l FAILED: $(cat err.txt)"; exit 1; }
    python3 -c "
import json; e = json.load(open('out/stats.json'))['errors']
print('$d $l', e['normal_mean_deg'], e['silhouette_mismatch'])" >> views.txt
  done
done
python3 - views.txt <<'P'
import collections, sys
rows = [line.split() for line in open(sys.argv[1])]
print(f'{"view":>10} {"lattice":>7} {"normal mean":>12} {"silhouette":>10}')
for d, l, e, s in rows:
    print(f'{d:>10} {l:>7} {float(e):11.2f}° {100 * float(s):9.2f}%')
for name, keep in (("all 14 views", lambda d: True), ("5 views from above", lambda d: d.split(",")[2] == "1")):
    mean = collections.defaultdict(list)
    for d, l, e, s in rows:
        if keep(d):
            mean[l].append(float(e))
    m = {l: sum(v) / len(v) for l, v in mean.items()}
    print(f'{name}: ' + ", ".join(f'{l.upper()} {m[l]:.2f}° ({m[l] / m["cc"]:.2f}× CC)' for l in ("cc", "bcc", "fcc")))
P
