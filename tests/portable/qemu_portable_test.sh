#!/bin/sh
# A default-flags (-march=x86-64-v2) build on CPUs older than this machine's: `lodge features`
# and `lodge generate` (random tiny bundle, 2 DDIM steps) under qemu-user's TCG emulation of a
# Haswell (AVX2 + FMA, no AVX-512) and a Nehalem (SSE4.2, no AVX) CPU, compared with the run on
# this machine.
#   * no SIGILL: every run must exit 0;
#   * features: byte-identical on every CPU (the SIMD kernels are bit-exact at every level);
#   * generate: byte-identical where the numerics fingerprint (sidecar "numerics") equals this
#     machine's; where it differs (Nehalem: no FMA, so glibc's and SLEEF's non-FMA paths) the
#     output must have the same size, and the test prints whether the bytes differ.
# Exit 77 (ctest SKIP) with the reason when qemu-user is not installed or the build is native.
# usage: qemu_portable_test.sh LODGE AUDIO_CLIP FEATURES_NPY SCRATCH_DIR NATIVE(ON|OFF)
set -u
lodge=$1 clip=$2 features=$3 dir=$4 native=$5
if [ "$native" = ON ]; then
  echo "SKIP: built with -DLODGE_NATIVE=ON (-march=native): not meant to run on other CPUs"
  exit 77
fi
if ! command -v qemu-x86_64 >/dev/null 2>&1; then
  echo "SKIP: qemu-user is not installed (apt-get install qemu-user): no emulated older CPU"
  exit 77
fi
fail() { echo "FAIL: $*"; exit 1; }
numerics() { sed -n 's/.*"fingerprint": "\([^"]*\)".*/\1/p' "$1"; }
rm -rf "$dir" && mkdir -p "$dir" || fail "cannot create $dir"
"$lodge" convert --random --preset tiny --seed 3 -o "$dir/tiny.safetensors" >/dev/null ||
  fail "lodge convert --random --preset tiny"
run() {  # run NAME [qemu-x86_64 -cpu CPU]: features + generate into $dir/NAME
  name=$1; shift
  mkdir -p "$dir/$name" || fail "cannot create $dir/$name"
  "$@" "$lodge" features "$clip" -o "$dir/$name/features.npy" >"$dir/$name.log" 2>&1 ||
    fail "$name: lodge features exited $? ($(tail -n 3 "$dir/$name.log"))"
  "$@" "$lodge" generate -m "$dir/tiny.safetensors" --features "$features" --steps 2 --seed 5 \
    --name dance -o "$dir/$name" >>"$dir/$name.log" 2>&1 ||
    fail "$name: lodge generate exited $? ($(tail -n 3 "$dir/$name.log"))"
}
run host
host_numerics=$(numerics "$dir/host/dance.json")
[ -n "$host_numerics" ] || fail "no numerics fingerprint in $dir/host/dance.json"
echo "host: numerics $host_numerics"
for cpu in Haswell Nehalem; do
  run "$cpu" qemu-x86_64 -cpu "$cpu"
  cmp -s "$dir/host/features.npy" "$dir/$cpu/features.npy" ||
    fail "$cpu: lodge features output differs from this machine's"
  n=$(numerics "$dir/$cpu/dance.json")
  if [ "$n" = "$host_numerics" ]; then
    cmp -s "$dir/host/dance.npy" "$dir/$cpu/dance.npy" ||
      fail "$cpu: same numerics $n as this machine but a different dance.npy"
    echo "$cpu: ok, numerics $n (same): features and dance byte-identical"
  else
    [ "$(wc -c <"$dir/host/dance.npy")" = "$(wc -c <"$dir/$cpu/dance.npy")" ] ||
      fail "$cpu: dance.npy has another size"
    same=identical; cmp -s "$dir/host/dance.npy" "$dir/$cpu/dance.npy" || same="different bytes"
    echo "$cpu: ok, numerics $n (differs): features byte-identical, dance $same"
  fi
done
echo "PASS"
