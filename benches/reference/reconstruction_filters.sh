#!/bin/bash
# Renders every (signal, lattice, reconstruction filter) of docs/accuracy.md ("Reconstruction
# filters") and prints one row each: `cargo build --release && benches/reference/reconstruction_filters.sh`
BIN="$(cd "$(dirname "$0")/../.." && pwd)/target/release/latticeray"
cd "$(mktemp -d)"
for signal in ml sphere; do
  if [ $signal = ml ]; then
    vol='{"synthetic": {"kind": "marschner_lobb", "size": [41,41,41]}}'; cam='{"eye": [100,-60,80], "target": [20,20,20]}'
  else
    vol='{"synthetic": {"kind": "sphere", "size": [64,64,64], "radius": 20}}'; cam='{"eye": [100,-60,80], "target": [31.5,31.5,31.5]}'
  fi
  for lf in cc:coset_bspline bcc:coset_bspline bcc:box_bcc_linear bcc:box_bcc_quintic fcc:coset_bspline fcc:box_fcc_six; do
    l=${lf%%:*}; f=${lf#*:}
    name=$signal-$l-$f
    cat > $name.json <<J
{"volume": $vol, "lattice": {"kind": "$l", "density": 1}, "surface": {"estimator": "gradient", "reconstruction": "$f"},
 "camera": $cam, "image": {"width": 256, "height": 256}, "outputs": ["color", "depth", "normal", "errors"]}
J
    $BIN render $name.json --out out-$name > /dev/null 2> err-$name.txt || { echo "$name FAILED: $(cat err-$name.txt)"; continue; }
    python3 - "$name" out-$name/stats.json <<'P'
import json,sys
s=json.load(open(sys.argv[2])); e=s["errors"]; t=s["timings_ms"]
print(f'{sys.argv[1]:32s} normal mean {e["normal_mean_deg"]:6.2f} p95 {e["normal_p95_deg"]:6.2f} silhouette {100*e["silhouette_mismatch"]:5.2f}% depth p95 {e["depth_p95"]:.3f} | surface {t["surface"]:8.0f} ms render {t["render"]:8.0f} ms total {t["total"]:8.0f} ms samples {s["samples"]}')
P
  done
done
