#!/bin/sh
# Renders the documentation's pictures listed in docs/figures.txt into the
# folder OUT (created if needed) with the release build. Run from anywhere:
#   docs/render-figures.sh OUT                # every figure
#   docs/render-figures.sh OUT NAME.png ...   # only those named
# It never writes over the committed pictures unless asked to:
#   docs/render-figures.sh docs/images        # refresh them (then commit)
set -eu
if [ $# -lt 1 ] || [ -z "$1" ] || [ "${1#-}" != "$1" ]; then
    echo "usage: $0 OUT [NAME.png ...]   (renders docs/figures.txt into the folder OUT)" >&2
    exit 2
fi
mkdir -p "$1"
out=$(cd "$1" && pwd)
shift
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
cargo build --release --quiet
bin=target/release/dofray
found=0
while read -r name args; do
    case "$name" in '' | '#'*) continue ;; esac
    if [ $# -gt 0 ]; then
        wanted=0
        for n in "$@"; do [ "$n" = "$name" ] && wanted=1; done
        [ $wanted = 1 ] || continue
    fi
    found=$((found + 1))
    echo "$name: dofray render $args"
    # shellcheck disable=SC2086 # the arguments are words by design
    "$bin" render $args --quiet -o "$out/$name"
done < docs/figures.txt
# The contact sheets of docs/animation.md: 8 frames of each example
# animation, `dofray render --contact-sheet` (not in docs/figures.txt,
# whose lines are single renders that tests/figures.rs checks).
for s in rack-focus aperture-ramp dolly-zoom; do
    name=animation-$s.png
    if [ $# -gt 0 ]; then
        wanted=0
        for n in "$@"; do [ "$n" = "$name" ] && wanted=1; done
        [ $wanted = 1 ] || continue
    fi
    found=$((found + 1))
    echo "$name: dofray render scenes/animation/$s.toml --contact-sheet"
    "$bin" render "scenes/animation/$s.toml" --quiet --contact-sheet "$out/$name"
done
# The pictures of docs/realistic-lens.md: the demo through each built-in lens
# and through the thin lens of the same focal length and f-number, 320x180,
# 64 spp, and the bokeh close-up (not in docs/figures.txt: at a quarter of
# the size and samples, the colour noise of dispersion comes too close to
# the check's tolerance).
for s in double-gauss-50mm wide-28mm fisheye-10mm telephoto-250mm achromat-100mm \
    thin-double-gauss-50mm thin-wide-28mm thin-fisheye-10mm thin-telephoto-250mm thin-achromat-100mm \
    bokeh-double-gauss-50mm; do
    name=lens-$s.png
    if [ $# -gt 0 ]; then
        wanted=0
        for n in "$@"; do [ "$n" = "$name" ] && wanted=1; done
        [ $wanted = 1 ] || continue
    fi
    found=$((found + 1))
    case $s in
    bokeh-*) args="scenes/lenses/$s.toml --spp 256" ;;
    *) args="scenes/lenses/demo-$s.toml --width 320 --height 180 --spp 64" ;;
    esac
    echo "$name: dofray render $args"
    # shellcheck disable=SC2086 # the arguments are words by design
    "$bin" render $args --quiet -o "$out/$name"
done
if [ $# -gt 0 ] && [ $found -ne $# ]; then
    echo "error: not every NAME is in docs/figures.txt, the contact sheets or the lens pictures ($found of $# found)" >&2
    exit 2
fi
