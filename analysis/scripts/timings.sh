#!/usr/bin/env bash
# What a newcomer waits for, measured: a fresh clone of HEAD in a scratch folder, then
#   make figures   (compiling included), timed;
#   make test      right after it, timed, with the number of crates it compiled and tests it ran;
#   make install   into a scratch root, timed, then `drifter map --case parabolic-constant`;
# the build folder's footprint and the pipeline binary's size. The table is written into
# docs/timings.md and between the timings markers of README.md of the repository it was run from
# (`make timings`). The times are this machine's, one sample each.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
scratch=${TIMINGS_SCRATCH:-$(mktemp -d)}
keep=${TIMINGS_KEEP:-}
cleanup() { if [ -z "$keep" ]; then rm -rf "$scratch"; fi; }
trap cleanup EXIT

commit=$(git -C "$repo" rev-parse --short HEAD)
if ! git -C "$repo" diff --quiet HEAD; then commit="$commit+dirty (uncommitted changes are not timed)"; fi
clone="$scratch/drifter"
git clone -q "$repo" "$clone"
cd "$clone"

seconds() { local start=$1; echo $(( $(date +%s) - start )); }
minutes() { awk -v s="$1" 'BEGIN { printf "%d min %02d s", s / 60, s % 60 }'; }

echo "== make figures (fresh clone $commit)"
start=$(date +%s)
make figures > "$scratch/figures.log" 2>&1 || { tail -30 "$scratch/figures.log"; exit 1; }
figures_s=$(seconds "$start")
echo "make figures: $(minutes "$figures_s")"
footprint_figures=$(du -sb target | cut -f1)

echo "== make test"
start=$(date +%s)
make test > "$scratch/test.log" 2>&1 || { tail -30 "$scratch/test.log"; exit 1; }
test_s=$(seconds "$start")
compiled=$(grep -c '^ *Compiling ' "$scratch/test.log" || true)
tests=$(awk '/^test result:/ { n += $4 } END { print n + 0 }' "$scratch/test.log")
echo "make test: $(minutes "$test_s"), $tests tests, $compiled crates compiled"
footprint=$(du -sb target | cut -f1)
binary=$(stat -c %s target/debug/drifter)

echo "== make install, then drifter map"
start=$(date +%s)
CARGO_INSTALL_ROOT="$scratch/root" CARGO_TARGET_DIR="$scratch/install-target" make install \
  > "$scratch/install.log" 2>&1 || { tail -30 "$scratch/install.log"; exit 1; }
install_s=$(seconds "$start")
installed=$(stat -c %s "$scratch/root/bin/drifter")
rm -rf "$scratch/install-target"
start=$(date +%s%N)
(cd "$scratch" && PATH="$scratch/root/bin:$PATH" drifter --quiet map --case parabolic-constant --out m.svg)
map_s=$(awk -v n="$(( $(date +%s%N) - start ))" 'BEGIN { printf "%.2f", n / 1e9 }')
test -s "$scratch/m.svg"

gb() { awk -v b="$1" 'BEGIN { printf "%.1f GB", b / 1e9 }'; }
mb() { awk -v b="$1" 'BEGIN { printf "%.0f MB", b / 1e6 }'; }
table=$(cat <<EOF
| step, from a fresh clone | time | size |
|---|---|---|
| \`make figures\` (compiling included) | $(minutes "$figures_s") | \`target/\` $(gb "$footprint_figures") |
| \`make test\` right after it ($tests tests, $compiled crates compiled) | $(minutes "$test_s") | \`target/\` $(gb "$footprint"), \`target/debug/drifter\` $(mb "$binary") |
| \`make install\` (optimised, into cargo's bin folder) | $(minutes "$install_s") | \`drifter\` $(mb "$installed") |
| \`drifter map --case parabolic-constant --out m.svg\` | ${map_s} s | |

Measured by \`make timings\` on $(date -u +%F) at commit $commit, on a machine with $(nproc) cores
and $(free -g | awk '/^Mem:/ { print $2 }') GiB of memory, one sample each.
EOF
)
echo "$table"

doc="$repo/docs/timings.md"
{
  echo "# What a fresh clone costs"
  echo
  echo "Written by \`make timings\` (\`analysis/scripts/timings.sh\`): a fresh clone of HEAD in a"
  echo "scratch folder, \`make figures\`, then \`make test\`, then \`make install\` into a scratch root"
  echo "and one map from the installed binary. The README shows the same table."
  echo
  echo "$table"
} > "$doc.tmp"
mv "$doc.tmp" "$doc"

readme="$repo/README.md"
awk -v table="$table" '
  /^<!-- begin timings -->$/ { print; print table; skip = 1; next }
  /^<!-- end timings -->$/ { skip = 0 }
  !skip { print }
' "$readme" > "$readme.tmp"
mv "$readme.tmp" "$readme"
echo "written: $doc and the timings section of $readme"
