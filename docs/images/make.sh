#!/usr/bin/env bash
# Remake the README pictures from the demo's and the example graphs' outputs with `trinodes plot`
# and `trinodes compare`. Run from the repository root:  bash docs/images/make.sh
set -euo pipefail
out=$(mktemp -d)
trinodes demo -o "$out" > /dev/null
photo=trinodes/data/demo/starry_night.jpg
trinodes plot "$photo" --structure "$out/structure.json" --target "$out/structure_rotated.json" \
    --title "The Starry Night: fitted structure (k = 3), yellow triangle turned by -50 deg" \
    -o docs/images/demo_cloud.png
view=(--view "Un-tone-mapped")  # show the sRGB files as any image viewer would
trinodes compare "$photo" "$out/1_rotate_hue.png" "$out/2_vividness.png" \
    "$out/3_filter_project.png" "$out/4_filter_spread.png" "${view[@]}" \
    --labels "input" "recolor: yellow -50 deg" "vividness: yellow x0.4, blue x1.6" \
             "filter factor 0" "filter factor 1.5" \
    --height 200 --columns 3 -o docs/images/demo_sheet.png
for g in recolor_layer_cdl luma_keyed_exposure matte_edit; do
    trinodes render "graphs/$g.json" --set "out.path=$out/$g.png" --quiet
done
trinodes compare trinodes/data/demo/oranges.jpg "$out/recolor_layer_cdl.png" \
    "$out/luma_keyed_exposure.png" "$out/matte_edit.png" "${view[@]}" \
    --labels "input" "recolor under a structure layer + CDL" "luma-keyed exposure" \
             "grade under a painted matte" \
    --height 220 --columns 4 -o docs/images/composed_sheet.png
rm -rf "$out"
