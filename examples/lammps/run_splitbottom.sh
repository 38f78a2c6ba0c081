#!/bin/sh
# A small linear split-bottom cell in LAMMPS (GRANULAR package), then its
# fields with shearfree. Not run in CI: it needs the PyPI `lammps` wheel.
#
#   python3 -m venv lmp && lmp/bin/pip install "lammps[mpi]"
#   LMP_VENV=lmp examples/lammps/run_splitbottom.sh [OUT]
#
# The defaults (572 grains, 16 x 4 box, 65 snapshots) run in about 15 s on
# one core; tests/data/lammps holds five of its snapshots, gzipped. The
# cell of ../shared/dem (6,400 grains, 200 snapshots) takes the variables
# of its README instead.
set -eu
venv=${LMP_VENV:?set LMP_VENV to a venv with the lammps wheel}
out=${1:-run}
here=$(cd "$(dirname "$0")" && pwd)
lmp=$(ls "$venv"/lib/python3*/site-packages/lammps/lmp)
mkdir -p "$out/run"
cd "$out"
LD_LIBRARY_PATH="$venv/lib" "$lmp" -in "$here/in.splitbottom" \
  -var Lx 16 -var Ly 4 -var ztop 14.0 -var kn 2.0e4 -var dt 6.0e-4 -var Vhalf 0.03 \
  -var nsettle 30000 -var ntrans 100000 -var navg 64000 -var ndump 1000 -log run/log.lammps
cd - > /dev/null
# Fields (one zone at x = 0, the other at the periodic edge), then mu(theta) in the central zone.
cargo run --release -- coarse-grain $(ls -v "$out"/run/dump.*.lammpstrj) --geometry planar \
  --grid -8:8:33,0:8:17 --width 1.5 --csv "$out/fields.csv"
cargo run --release -- measure --geometry planar --data "$out/fields.csv" --theta-range -1.2:1.2 || true
