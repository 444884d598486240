# Cross-compiling for 64-bit ARM Linux on a Debian 12 x86-64 host, against the arm64 packages of
# the dependencies (Debian multiarch: dpkg --add-architecture arm64; scripts/test-aarch64.sh).
# Tests run through qemu-aarch64 (user mode); the CPU it emulates comes from QEMU_CPU.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
# Multiarch: arm64 libraries and their CMake packages live in /usr/lib/aarch64-linux-gnu, the
# architecture-independent headers (Eigen, nlohmann/json, CLI11) in /usr/include.
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
# `-L /`: the arm64 loader and libc of the multiarch packages. `-L /usr/aarch64-linux-gnu` would
# pair the cross toolchain's libc with the multiarch loader, and on Debian 12 any threaded
# program then spins forever inside qemu.
find_program(PARVIS_QEMU_AARCH64 qemu-aarch64 REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR ${PARVIS_QEMU_AARCH64} -L /)
