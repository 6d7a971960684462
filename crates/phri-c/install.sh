#!/usr/bin/env bash
# Builds the C library of phri (crates/phri-c) and installs it in the layout of `make install`,
# the layout and names of cargo-c's `cargo cinstall`:
#
#   PREFIX/include/phri/phri.h
#   PREFIX/LIBDIR/libphri.so.0.1.0          the shared library, SONAME libphri.so.0.1
#   PREFIX/LIBDIR/libphri.so.0.1 -> libphri.so.0.1.0
#   PREFIX/LIBDIR/libphri.so     -> libphri.so.0.1        (what -lphri finds at link time)
#   PREFIX/LIBDIR/libphri.a                  the static library
#   PREFIX/LIBDIR/pkgconfig/phri.pc          pkg-config --cflags --libs [--static] phri
#   PREFIX/LIBDIR/cmake/phri/phriConfig.cmake, phriConfigVersion.cmake
#                                            find_package(phri 0.1 CONFIG): targets phri::phri
#                                            (shared) and phri::phri_static
#
# (macOS: libphri.0.1.0.dylib, libphri.0.1.dylib, libphri.dylib, install name
# @rpath/libphri.0.1.dylib.) The SONAME's version is the part of the crate version within which
# releases keep the ABI under semver: 0.minor before 1.0, the major after (crates/phri-c/build.rs
# sets it at link time).
#
# Why a script and not cargo-c itself: `cargo install cargo-c` compiles cargo as a library,
# with its dependencies (among them libgit2 and curl from C sources, and OpenSSL's, whose
# development files it needs), on every clean CI machine: on a shared 2-core machine 0.10.24
# (the newest that builds with rustc 1.95; 0.10.26 needs 1.97) had compiled 348 crates and was
# still building after 30 min (docs/embedding-c.md); and Debian's packaged cargo-c
# (0.9.14 in bookworm) predates the current manifest format: `cargo cbuild` stops at this
# workspace's `resolver = "3"`. The script does the same few steps with cargo, install(1) and
# ln(1) in seconds; it installs the names and layout `cargo cinstall --prefix PREFIX` uses
# (library libphri, header in include/phri/, phri.pc), plus the CMake package files, which
# cargo-c does not write.
#
# Usage: crates/phri-c/install.sh [--prefix DIR] [--libdir DIR] [--destdir DIR] [--no-build]
#   --prefix   where the library will live (default /usr/local); written into phri.pc
#   --libdir   library directory relative to the prefix (default lib; e.g. lib/x86_64-linux-gnu)
#   --destdir  staging root prepended to every installed path, as make's DESTDIR (packaging)
#   --no-build install what `cargo build --release -p phri-c` already built
# CARGO_TARGET_DIR is honoured. The installed tree is relocatable for CMake (phriConfig.cmake
# finds the prefix from its own location); phri.pc names the prefix given, as cargo-c's does
# (`pkg-config --define-prefix` relocates it).
set -euo pipefail

prefix=/usr/local libdir=lib destdir="" build=1
while [ $# -gt 0 ]; do
    case "$1" in
        --prefix) prefix="$2"; shift 2 ;;
        --prefix=*) prefix="${1#*=}"; shift ;;
        --libdir) libdir="$2"; shift 2 ;;
        --libdir=*) libdir="${1#*=}"; shift ;;
        --destdir) destdir="$2"; shift 2 ;;
        --destdir=*) destdir="${1#*=}"; shift ;;
        --no-build) build=0; shift ;;
        -h | --help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        *) echo "install.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    esac
done
case "$prefix" in /*) ;; *) echo "install.sh: --prefix must be an absolute path, got '$prefix'" >&2; exit 2 ;; esac
case "$libdir" in /* | *..*) echo "install.sh: --libdir must be relative to the prefix, got '$libdir'" >&2; exit 2 ;; esac
prefix="${prefix%/}" libdir="${libdir%/}"

crate_dir="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$crate_dir/../.." && pwd)"
cd "$root"
target="${CARGO_TARGET_DIR:-target}"
case "$target" in /*) ;; *) target="$root/$target" ;; esac

# The version of the crate (the workspace's), e.g. 0.1.0, and its ABI-compatible part.
version="$(cargo pkgid -p phri-c | sed 's/.*[#@]//')"
IFS=. read -r major minor patch <<<"${version%%[-+]*}"
if [ "$major" -gt 0 ]; then compat="$major"
elif [ "$minor" -gt 0 ]; then compat="0.$minor"
else compat="0.0.$patch"; fi

# Build, and ask rustc which system libraries a static link needs (the --print is the one
# extra argument, so cargo rebuilds only this crate when it differs from a plain build).
native_libs_file="$target/release/phri-native-static-libs.txt"
if [ "$build" = 1 ]; then
    mkdir -p "$target/release"
    cargo rustc --release -p phri-c --quiet --crate-type cdylib,staticlib -- \
        --print native-static-libs 2>"$target/phri-rustc-stderr.txt" || {
        cat "$target/phri-rustc-stderr.txt" >&2
        exit 1
    }
    sed -n 's/^note: native-static-libs: //p' "$target/phri-rustc-stderr.txt" | tail -n 1 \
        >"$native_libs_file"
fi
native_libs="$(cat "$native_libs_file" 2>/dev/null || true)"
if [ -z "$native_libs" ]; then
    # --no-build after a plain cargo build: the list rustc printed for Linux with glibc.
    native_libs="-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc"
fi

case "$(uname -s)" in
    Darwin)
        built="$target/release/libphri_c.dylib"
        real="libphri.$version.dylib" soname="libphri.$compat.dylib" dev="libphri.dylib" ;;
    *)
        built="$target/release/libphri_c.so"
        real="libphri.so.$version" soname="libphri.so.$compat" dev="libphri.so" ;;
esac
for f in "$built" "$target/release/libphri_c.a"; do
    [ -f "$f" ] || { echo "install.sh: $f is missing (build with cargo build --release -p phri-c)" >&2; exit 1; }
done

inc="$destdir$prefix/include/phri"
lib="$destdir$prefix/$libdir"
install -d "$inc" "$lib/pkgconfig" "$lib/cmake/phri"
install -m 644 crates/phri-c/include/phri.h "$inc/phri.h"
install -m 755 "$built" "$lib/$real"
install -m 644 "$target/release/libphri_c.a" "$lib/libphri.a"
ln -sfn "$real" "$lib/$soname"
ln -sfn "$soname" "$lib/$dev"

cat >"$lib/pkgconfig/phri.pc" <<EOF
prefix=$prefix
exec_prefix=\${prefix}
libdir=\${exec_prefix}/$libdir
includedir=\${prefix}/include

Name: phri
Description: Sensorless collision detection, contact estimation and reaction for planar robot arms (C ABI)
Version: $version
Libs: -L\${libdir} -lphri
Libs.private: $native_libs
Cflags: -I\${includedir}/phri
EOF

# The prefix seen from LIBDIR/cmake/phri: one ".." per component of LIBDIR, plus two.
up="../.."
IFS=/ read -r -a parts <<<"$libdir"
for _ in "${parts[@]}"; do up="$up/.."; done
# CMake takes library names without -l. The size of a pointer, for the version check.
pointer_bytes=$(( $(getconf LONG_BIT) / 8 ))
cmake_libs="$(printf '%s\n' $native_libs | sed 's/^-l//' | paste -sd ';' -)"

cat >"$lib/cmake/phri/phriConfig.cmake" <<EOF
# CMake package configuration of phri $version (C ABI), written by crates/phri-c/install.sh.
#   find_package(phri 0.1 CONFIG REQUIRED)
#   target_link_libraries(app PRIVATE phri::phri)          # shared: libphri.so ($soname)
#   target_link_libraries(app PRIVATE phri::phri_static)   # static: libphri.a
# The prefix is found from this file's location, so the installed tree may be moved.
get_filename_component(_phri_prefix "\${CMAKE_CURRENT_LIST_DIR}/$up" ABSOLUTE)
set(phri_INCLUDE_DIRS "\${_phri_prefix}/include/phri")

if(NOT TARGET phri::phri)
  add_library(phri::phri SHARED IMPORTED)
  set_target_properties(phri::phri PROPERTIES
    IMPORTED_LOCATION "\${_phri_prefix}/$libdir/$real"
    IMPORTED_SONAME "$soname"
    INTERFACE_INCLUDE_DIRECTORIES "\${phri_INCLUDE_DIRS}")
endif()
if(NOT TARGET phri::phri_static)
  add_library(phri::phri_static STATIC IMPORTED)
  set_target_properties(phri::phri_static PROPERTIES
    IMPORTED_LOCATION "\${_phri_prefix}/$libdir/libphri.a"
    IMPORTED_LINK_INTERFACE_LANGUAGES "C"
    INTERFACE_INCLUDE_DIRECTORIES "\${phri_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "$cmake_libs")
endif()
set(phri_LIBRARIES phri::phri)
unset(_phri_prefix)
EOF

cat >"$lib/cmake/phri/phriConfigVersion.cmake" <<EOF
# Version check of phri $version for find_package(phri <version>): compatible when the request
# is not newer and names the same ABI series ($compat), the rule of the SONAME.
set(PACKAGE_VERSION "$version")
set(PACKAGE_VERSION_COMPATIBLE FALSE)
set(PACKAGE_VERSION_EXACT FALSE)
if(NOT PACKAGE_FIND_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE TRUE)   # find_package(phri CONFIG): any version
elseif(NOT PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)
  if("$major" STREQUAL "0")
    if(PACKAGE_FIND_VERSION_MAJOR STREQUAL "0" AND PACKAGE_FIND_VERSION_MINOR STREQUAL "$minor")
      set(PACKAGE_VERSION_COMPATIBLE TRUE)
    endif()
  elseif(PACKAGE_FIND_VERSION_MAJOR STREQUAL "$major")
    set(PACKAGE_VERSION_COMPATIBLE TRUE)
  endif()
endif()
if(PACKAGE_FIND_VERSION STREQUAL PACKAGE_VERSION)
  set(PACKAGE_VERSION_EXACT TRUE)
endif()
# A 64-bit library is of no use to a 32-bit project, and the other way round.
if(NOT "\${CMAKE_SIZEOF_VOID_P}" STREQUAL "" AND NOT "\${CMAKE_SIZEOF_VOID_P}" STREQUAL "$pointer_bytes")
  set(PACKAGE_VERSION "\${PACKAGE_VERSION} ($((pointer_bytes * 8))-bit)")
  set(PACKAGE_VERSION_UNSUITABLE TRUE)
endif()
EOF

echo "installed phri $version (SONAME $soname) into $destdir$prefix"
