#!/usr/bin/env bash
# The Figure 7 sequence (docs/accuracy.md, "Shape control") on the bundled self-intersecting figure-eight tube: track it,
# then make it 80% thicker, add a wave, straighten it (each from the original), and render the
# results. Needs build/bin/ffit (tools/bootstrap) and python3-matplotlib for the pictures.
# usage: tools/figure7/run.sh [OUTPUT-DIRECTORY]   (default data/samples/figure7)
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-data/samples/figure7}"
mkdir -p "$out"
ffit=build/bin/ffit
tube=data/samples/figure-eight-tube.off
[ -f "$tube" ] || python3 tools/figure7/make_tube.py "$tube"
"$ffit" extend "$tube" --template tube --start 17,0,0 --json "$out/fit.json" --mesh "$out/swept.ply" --plot "$out/steps.svg" 2>/dev/null
"$ffit" deform "$tube" --fit "$out/fit.json" --scale radius=1.8 --out "$out/thicker.off" --json "$out/thicker.json"
"$ffit" deform "$tube" --fit "$out/fit.json" --wave 1.2,12 --out "$out/wave.off" --json "$out/wave.json"
"$ffit" deform "$tube" --fit "$out/fit.json" --straighten --out "$out/straight.off" --json "$out/straight.json"
if /usr/bin/python3 -c "import matplotlib" 2>/dev/null; then
  /usr/bin/python3 tools/figure7/render.py "$out/figure7.png" "scan" "$tube" "diameter +80%" "$out/thicker.off" \
    "wave" "$out/wave.off"
  /usr/bin/python3 tools/figure7/render.py "$out/figure7-straight.png" "straightened" "$out/straight.off"
else
  echo "tools/figure7/run.sh: python3-matplotlib is not installed: no pictures (apt-get install python3-matplotlib)" >&2
fi
