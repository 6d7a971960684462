#!/usr/bin/env bash
# Builds consumer.c and consumer.cpp as a project outside the phri repository would, against
# phri installed at PREFIX (crates/phri-c/install.sh --prefix PREFIX): with CMake's
# find_package(phri CONFIG) (shared and static) and with pkg-config (shared). Then it removes
# every build directory and runs the programs, which must find libphri through the SONAME
# recorded at link time and the installed prefix, nothing else.
#
# Usage: crates/phri-c/consumer/check.sh PREFIX WORKDIR
set -euo pipefail
prefix="$(cd "$1" && pwd)" work="$2"
here="$(cd "$(dirname "$0")" && pwd)"
lib="$prefix/lib"
mkdir -p "$work"
work="$(cd "$work" && pwd)"
rm -rf "$work/src" "$work/build" "$work/bin"
mkdir -p "$work/bin"
# The consumer's sources, copied out of the repository (nothing resolves relative to it).
cp -r "$here" "$work/src"
rm -f "$work/src/check.sh"

# The installed shared library carries its SONAME.
soname="$(readelf -d "$lib/libphri.so" | sed -n 's/.*(SONAME).*\[\(.*\)\]/\1/p')"
readelf -d "$lib/libphri.so" | grep SONAME
[ -n "$soname" ] || { echo "libphri.so has no SONAME" >&2; exit 1; }
[ -e "$lib/$soname" ] || { echo "no $lib/$soname for the SONAME" >&2; exit 1; }

echo "--- CMake: find_package(phri CONFIG)"
# The version file accepts a request of the same ABI series (0.MINOR before 1.0) and no newer.
version="$(sed -n 's/^Version: //p' "$lib/pkgconfig/phri.pc")"
IFS=. read -r major minor _ <<<"$version"
cat >"$work/version.cmake" <<'EOF_CMAKE'
string(REPLACE "." ";" _parts "${PACKAGE_FIND_VERSION}")
list(GET _parts 0 PACKAGE_FIND_VERSION_MAJOR)
list(GET _parts 1 PACKAGE_FIND_VERSION_MINOR)
include("${FILE}")
message("${PACKAGE_FIND_VERSION}:${PACKAGE_VERSION_COMPATIBLE}")
EOF_CMAKE
for case in "$major.$minor:TRUE" "$major.$((minor + 1)):FALSE" "$((major + 1)).0:FALSE"; do
    got="$(cmake -DFILE="$lib/cmake/phri/phriConfigVersion.cmake" \
        -DPACKAGE_FIND_VERSION="${case%:*}" -P "$work/version.cmake" 2>&1)"
    [ "$got" = "$case" ] || { echo "phriConfigVersion.cmake: $got, expected $case" >&2; exit 1; }
done
echo "phriConfigVersion.cmake of $version: $major.$minor compatible, $major.$((minor + 1)) and $((major + 1)).0 not"
cmake -S "$work/src" -B "$work/build/cmake" -DCMAKE_PREFIX_PATH="$prefix" \
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_FLAGS="-Wall -Wextra -Werror -pedantic" \
    -DCMAKE_CXX_FLAGS="-Wall -Wextra -Werror -pedantic" >"$work/cmake.log" ||
    { cat "$work/cmake.log" >&2; exit 1; }
grep "phri .* from" "$work/cmake.log"
cmake --build "$work/build/cmake" -j 2 >>"$work/cmake.log" || { cat "$work/cmake.log" >&2; exit 1; }
for exe in consumer_c consumer_cpp consumer_cpp_static; do
    cp "$work/build/cmake/$exe" "$work/bin/cmake_$exe"
done

echo "--- pkg-config: $(PKG_CONFIG_PATH="$lib/pkgconfig" pkg-config --cflags --libs phri)"
export PKG_CONFIG_PATH="$lib/pkgconfig"
[ "$(pkg-config --modversion phri)" = "$(sed -n 's/^Version: //p' "$lib/pkgconfig/phri.pc")" ]
rpath="-Wl,-rpath,$(pkg-config --variable=libdir phri)"
mkdir -p "$work/build/pkgconfig"
# shellcheck disable=SC2046  # pkg-config's output is a list of words
cc -std=c99 -O2 -Wall -Wextra -Werror -pedantic "$work/src/consumer.c" \
    $(pkg-config --cflags --libs phri) -lm "$rpath" -o "$work/build/pkgconfig/consumer_c"
# shellcheck disable=SC2046
c++ -std=c++17 -O2 -Wall -Wextra -Werror -pedantic "$work/src/consumer.cpp" \
    $(pkg-config --cflags --libs phri) "$rpath" -o "$work/build/pkgconfig/consumer_cpp"
cp "$work/build/pkgconfig/consumer_c" "$work/bin/pkgconfig_consumer_c"
cp "$work/build/pkgconfig/consumer_cpp" "$work/bin/pkgconfig_consumer_cpp"

# No build directory is left: the consumers' sources and build trees go.
rm -rf "$work/build" "$work/src"

echo "--- run, with the build directories removed"
for exe in "$work"/bin/*; do
    needed="$(readelf -d "$exe" | sed -n 's/.*(NEEDED).*\[\(libphri[^]]*\)\]/\1/p')"
    case "$exe" in
        *_static) [ -z "$needed" ] || { echo "$exe: links $needed, not libphri.a" >&2; exit 1; } ;;
        *) [ "$needed" = "$soname" ] || { echo "$exe: NEEDED '$needed', not $soname" >&2; exit 1; } ;;
    esac
    # The only directory recorded for finding it is the installed one (or none, static).
    runpath="$(readelf -d "$exe" | sed -n 's/.*(\(RUNPATH\|RPATH\)).*\[\(.*\)\]/\2/p')"
    case "$exe" in
        *_static) ;;
        *) [ "$runpath" = "$lib" ] || { echo "$exe: RUNPATH '$runpath', not $lib" >&2; exit 1; } ;;
    esac
    printf '%-26s NEEDED %-15s RUNPATH %s\n    ' "$(basename "$exe")" "${needed:--}" "${runpath:--}"
    "$exe"
done
