#!/bin/sh
# Remakes the gallery: one contact sheet of each built-in scene, 6 frames of 320×180 each.
#   sh docs/gallery/make.sh   (from the repository root, after cargo build --release)
set -e
out=$(mktemp -d)
for scene in $(./target/release/splash scenes | awk '{print $1}'); do
    ./target/release/splash render "$scene" --out "$out/$scene" --width 320 --height 180 \
        --every 10 --sheet-frames 6 --contact-sheet "docs/gallery/$scene.png" \
        --png-compression best -q
done
rm -rf "$out"
