#!/bin/sh
# The README's gallery: renders the gallery scenes on the modeled machine, writes their
# pictures to docs/gallery/ and their modeled frame times into the README between the
# `gallery:begin` and `gallery:end` markers. Rerun from the repository's root:
#
#   scripts/gallery.sh            # with target/release/ppsl, built first if missing
#   PPSL=path/to/ppsl scripts/gallery.sh
#
# Frame times are the machine model's (40 MHz, 16 renderers), not this computer's: any build
# of the same source gives the same pictures and figures.
set -eu

PPSL=${PPSL:-target/release/ppsl}
if [ ! -x "$PPSL" ]; then
    cargo build --release -p ppsl-runtime --bin ppsl
fi
out=docs/gallery
mkdir -p "$out"
stats=$(mktemp)
table=$(mktemp)
trap 'rm -f "$stats" "$table"' EXIT

field() { sed -n "s/^$1: //p" "$stats"; }

# One line per picture: the PNG's name, the scene, what it shows, extra render options.
while IFS='|' read -r name scene what options; do
    # shellcheck disable=SC2086 # the options are words
    "$PPSL" render "shaders/scenes/$scene" -o "$out/$name.png" -q --stats "$stats" $options
    raster=$(field raster_us)
    case $raster in
    null) raster="not modeled" ;;
    *) raster=$(printf '%.0f µs' "$raster") ;;
    esac
    printf '| ![%s](docs/gallery/%s.png) | `%s`%s: %s | %.0f µs | %s | %.0f µs | %s |\n' \
        "$name" "$name" "$scene" "${options:+ \`$options\`}" "$what" "$(field frame_us)" \
        "$raster" "$(field shade_us)" "$(field geometry | tr -d '"')" >>"$table"
done <<'SCENES'
lights|lights.toml|three colored lights, constant (left) and true (right) eye vector|
bump_fog|bump_fog.toml|Blinn bump mapping under exponential fog|
landscape|landscape.toml|Gardner's sky and terrain in one pass, quadratic cosine|
landscape_cos|landscape.toml|the same with the built-in cos|--set builtin_cos=true
textured|textured.toml|perspective uv on a plane (test texture) and a UV sphere (tiles.png)|
showcase|showcase.toml|four shaders, five materials in one frame|
point_lights|point_lights.toml|a positional light (left) and the true eye vector (right)|
library|library.toml|brushed metal, a spot light on the teapot, Gardner's texture on a backdrop|
SCENES

{
    echo '<!-- gallery:begin (scripts/gallery.sh writes this table) -->'
    echo '| picture | scene | frame | raster | shade | geometry |'
    echo '| --- | --- | --- | --- | --- | --- |'
    cat "$table"
    echo '<!-- gallery:end -->'
} >"$stats"
# Replace the table between the markers (or append it when the README has none yet).
if grep -q 'gallery:begin' README.md; then
    awk -v table="$stats" '
        /gallery:begin/ { while ((getline line < table) > 0) print line; skip = 1; next }
        /gallery:end/ { skip = 0; next }
        !skip { print }
    ' README.md >README.md.new
    mv README.md.new README.md
else
    cat "$stats" >>README.md
fi
