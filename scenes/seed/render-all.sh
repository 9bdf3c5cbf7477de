#!/bin/sh
# Renders the write-up's three figures (docs/seed-model.md) with the
# image-plane lens model into docs/images/. Run from anywhere:
#   scenes/seed/render-all.sh            # the three figures
#   scenes/seed/render-all.sh --extras   # plus the pinhole and equivalent-thin-lens comparisons
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
cargo build --release --quiet
bin=target/release/dofray
out=docs/images
mkdir -p "$out"
for s in focal2-aperture64 focal5-aperture128 banded-uniform; do
    "$bin" render "scenes/seed/$s.toml" -o "$out/seed-$s.png"
done
if [ "${1:-}" = "--extras" ]; then
    # The same view with a zero grid (a pinhole whose rays start on the image plane).
    "$bin" render scenes/seed/focal2-aperture64.toml --aperture-pixels 0 -o "$out/seed-pinhole.png"
    # The equivalent thin lens of figure 1 (square aperture, same focus).
    "$bin" render scenes/seed/thin-equivalent-focal2.toml -o "$out/seed-thin-equivalent-focal2.png"
    # Blur squares of small lights at several depths (the circle of confusion).
    "$bin" render scenes/seed/coc-lights.toml -o "$out/seed-coc-lights.png"
    "$bin" render scenes/seed/coc-lights.toml --jitter false --spp 16 -o "$out/seed-coc-lights-uniform.png"
fi
