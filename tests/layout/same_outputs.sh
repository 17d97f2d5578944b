#!/usr/bin/env bash
# Runs two cutface binaries on the shipped scenarios and compares every file they write, byte for
# byte, after dropping the wall-clock fields (timings differ from run to run). Used to show that a
# refactor leaves the outputs unchanged:
#   tests/layout/same_outputs.sh OLD_BINARY NEW_BINARY [WORKDIR]
# FULL=1 adds the full-size shear and cutting scenarios (minutes).
set -euo pipefail
old=$1 new=$2
work=${3:-$(mktemp -d)}
here=$(cd "$(dirname "$0")/../.." && pwd)
sc=$here/fixtures/scenarios
run_all() {
  local bin=$1 out=$2
  mkdir -p "$out" && cd "$out"
  "$bin" simulate --config "$sc/shear_small.toml" --out shear_small --threads 2 >/dev/null
  "$bin" simulate --config "$sc/cut_small.toml" --out cut_small --threads 2 >/dev/null
  "$bin" simulate --config "$sc/geometry_table.toml" --out geometry_table >/dev/null
  "$bin" simulate --config "$sc/geometry_lammps.toml" --out geometry_lammps >/dev/null
  "$bin" simulate --config "$sc/cut_small.toml" --sweep blade_angle_deg=30,60 --jobs 1 \
    --threads 1 --out sweep >/dev/null
  "$bin" render cut_small/particles.dump --bonds cut_small/bonds.dump --azimuths 0,90 --base both --images render_img --out render.csv >/dev/null
  "$bin" tool --config "$sc/cut_small.toml" --export tool.stl >/dev/null
  "$bin" calibrate --config "$sc/shear_small.toml" --target-force 12.0 --out calibrated \
    --max-runs 2 --threads 2 >/dev/null
  if [ "${FULL:-0}" = 1 ]; then
    "$bin" simulate --config "$sc/shear.toml" --out shear >/dev/null
    "$bin" simulate --config "$sc/cut.toml" --out cut >/dev/null
  fi
  cd - >/dev/null
}
run_all "$old" "$work/old"
run_all "$new" "$work/new"
python3 - "$work/old" "$work/new" <<'PY'
import csv, io, json, os, sys
TIMING = {"wall_s", "particle_steps_per_s", "timers", "elapsed_s", "run_wall_s", "seconds"}
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in TIMING}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
def norm(path):
    data = open(path, "rb").read()
    if path.endswith(".json"):
        return json.dumps(strip(json.loads(data)), sort_keys=True).encode()
    if path.endswith(".jsonl"):
        return b"\n".join(json.dumps(strip(json.loads(l)), sort_keys=True).encode()
                          for l in data.splitlines() if l.strip())
    if path.endswith(".csv"):
        rows = list(csv.reader(io.StringIO(data.decode())))
        if rows:
            keep = [i for i, c in enumerate(rows[0]) if c not in TIMING]
            rows = [[r[i] for i in keep if i < len(r)] for r in rows]
        return repr(rows).encode()
    return data
old, new = sys.argv[1], sys.argv[2]
files = lambda root: sorted(os.path.relpath(os.path.join(d, f), root)
                            for d, _, fs in os.walk(root) for f in fs)
a, b = files(old), files(new)
bad = 0
for f in sorted(set(a) ^ set(b)):
    print(f"only in {'old' if f in a else 'new'}: {f}"); bad += 1
for f in sorted(set(a) & set(b)):
    if norm(os.path.join(old, f)) != norm(os.path.join(new, f)):
        print(f"differs: {f}"); bad += 1
print(f"{len(set(a) & set(b))} files compared, {bad} differences")
sys.exit(1 if bad else 0)
PY
