#!/usr/bin/env bash
# Build LKH-3 3.0.8 for the benchmarks' live peer (benchmarks/_live_peers.py) from a source folder,
# into a cache folder outside the repository (LKH-3's licence is academic / non-commercial: it is
# never vendored here). See ../shared/research/peers.md.
#
#   bash benchmarks/build_lkh3.sh SRC [CACHE]     # prints the binary's path; then
#   export LKH3_BIN=$(bash benchmarks/build_lkh3.sh SRC)
#
# SRC: the LKH-3.0.8 folder, e.g. from the public fikisipi/elkai repository
#   (git -C <elkai clone> archive HEAD LKH-3.0.8 | tar -x -C /tmp).
# CACHE: default ${XDG_CACHE_HOME:-~/.cache}/sine_jax/lkh3.
# elkai's copy rewrites SRC/LKHmain.c for library use (parameters and problem as strings, a test
# main); its main is replaced here by a plain one: `LKH PARFILE` reads the parameter file (whose
# PROBLEM_FILE names the problem) and prints the best tour between TOUR_SECTION and -1, which is
# what _live_peers.lkh3_mtsp reads. An unmodified distribution (LKHmain.c without
# ElkaiSolveProblem) is built as it is; its TOUR_FILE is read instead.
set -euo pipefail
src=${1:?usage: build_lkh3.sh SRC [CACHE]}
cache=${2:-${XDG_CACHE_HOME:-$HOME/.cache}/sine_jax/lkh3}
test -f "$src/SRC/LKHmain.c" || { echo "build_lkh3.sh: $src/SRC/LKHmain.c not found" >&2; exit 2; }
mkdir -p "$cache"
rm -rf "$cache/LKH-3.0.8"
cp -r "$src" "$cache/LKH-3.0.8"
cd "$cache/LKH-3.0.8"
if grep -q ElkaiSolveProblem SRC/LKHmain.c; then
  # Keep the library part, drop elkai's test main, add a plain one.
  python3 - <<'PY'
import re, pathlib
p = pathlib.Path("SRC/LKHmain.c")
text = p.read_text()
cut = text.rindex("int main(")
main = r'''
int main(int argc, char *argv[])
{
    if (argc < 2) {
        fprintf(stderr, "usage: LKH PARFILE\n");
        return 2;
    }
    FILE *f = fopen(argv[1], "r");
    if (!f) {
        fprintf(stderr, "LKH: cannot open %s\n", argv[1]);
        return 2;
    }
    gbString params = gb_make_string("");
    char line[4096];
    while (fgets(line, sizeof line, f))
        params = gb_append_cstring(params, line);
    fclose(f);
    gbString problem = gb_make_string("");
    int size = 0, *tour = 0;
    ElkaiSolveProblem(params, problem, &size, &tour);
    printf("TOUR_SECTION\n");
    for (int i = 0; i < size; i++)
        printf("%d\n", tour[i]);
    printf("-1\n");
    return 0;
}
'''
p.write_text(text[:cut] + main)
PY
fi
mkdir -p SRC/OBJ
make -s >/dev/null 2>&1 || make
echo "$cache/LKH-3.0.8/LKH"
