# The snakeik C++17 core: kinematics and the exact IK solvers, without Python.
#
#   cmake -S cpp -B build && cmake --build build && ctest --test-dir build
#
# installs the headers, the static library and a CMake package (find_package(snakeik)).
cmake_minimum_required(VERSION 3.18)
project(snakeik_core VERSION 0.3.0 LANGUAGES CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
    set(_snakeik_top ON)
else()
    set(_snakeik_top OFF)
endif()
option(SNAKEIK_BUILD_TESTS "Build the C++ unit tests (ctest)" ${_snakeik_top})
option(SNAKEIK_BUILD_EXAMPLES "Build the example programs" ${_snakeik_top})
option(SNAKEIK_INSTALL "Install the headers, the library and the CMake package" ${_snakeik_top})
option(SNAKEIK_BUILD_BENCH "Build the benchmark drivers cpp/bench/bench_exact and teleop_rt" OFF)
set(SNAKEIK_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined (GCC/Clang)")

find_package(Threads REQUIRED)

add_library(snakeik_core STATIC
    src/kinematics.cpp
    src/exact_branch.cpp
    src/exact_short.cpp
    src/exact_batch.cpp
    src/exact_long.cpp
    src/exact_search.cpp
    src/teleop.cpp
    src/follow.cpp
    src/topp.cpp
    src/cspace.cpp
    src/geometry.cpp
    src/aim.cpp
    src/aim_long.cpp
    src/mesh.cpp
    src/mesh_field.cpp
)
add_library(snakeik::core ALIAS snakeik_core)
set_target_properties(snakeik_core PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME core OUTPUT_NAME snakeik_core)
target_compile_features(snakeik_core PUBLIC cxx_std_17)
target_include_directories(snakeik_core PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(snakeik_core PUBLIC Threads::Threads)

# Warnings are errors.  (Flags for the core's own sources only: users' builds are not touched.)
if(MSVC)
    target_compile_options(snakeik_core PRIVATE /W4 /WX /permissive-)
else()
    target_compile_options(snakeik_core PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror)
    # no fused multiply-add: the exact solvers keep numpy's rounding (the same answers as the Python solver);
    # no errno from sqrt (the core never reads errno: sqrt becomes one instruction, the values are the same)
    target_compile_options(snakeik_core PRIVATE -ffp-contract=off -fno-math-errno)
endif()

if(SNAKEIK_SANITIZE)
    if(MSVC)
        message(FATAL_ERROR "SNAKEIK_SANITIZE is for GCC/Clang")
    endif()
    target_compile_options(snakeik_core PUBLIC -fsanitize=${SNAKEIK_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
    target_link_options(snakeik_core PUBLIC -fsanitize=${SNAKEIK_SANITIZE})
endif()

if(SNAKEIK_BUILD_TESTS)
    enable_testing()
    foreach(name test_kinematics test_exact_short test_exact_long test_exact_search test_teleop test_follow test_topp test_cspace test_aim test_aim_long test_mesh)
        add_executable(${name} tests/${name}.cpp)
        target_link_libraries(${name} PRIVATE snakeik::core)
        if(NOT MSVC)
            target_compile_options(${name} PRIVATE -Wall -Wextra -Werror)
        endif()
        add_test(NAME ${name} COMMAND ${name})
    endforeach()
endif()

if(SNAKEIK_BUILD_EXAMPLES)
    add_executable(stream_1khz examples/stream_1khz.cpp)
    target_link_libraries(stream_1khz PRIVATE snakeik::core)
    if(NOT MSVC)
        target_compile_options(stream_1khz PRIVATE -Wall -Wextra -Werror)
    endif()
    add_executable(teleop_1khz examples/teleop_1khz.cpp)
    target_link_libraries(teleop_1khz PRIVATE snakeik::core)
    if(NOT MSVC)
        target_compile_options(teleop_1khz PRIVATE -Wall -Wextra -Werror)
    endif()
    add_executable(aim_lesion examples/aim_lesion.cpp)
    target_link_libraries(aim_lesion PRIVATE snakeik::core)
    if(NOT MSVC)
        target_compile_options(aim_lesion PRIVATE -Wall -Wextra -Werror)
    endif()
    if(SNAKEIK_BUILD_TESTS)
        # the examples run as tests too: 200 ticks at 1 kHz, exit 0 when every reachable target is reached
        # (stream_1khz) and no command leaves the joint limits (teleop_1khz); every reached aim within its
        # tolerances (aim_lesion)
        add_test(NAME example_stream_1khz COMMAND stream_1khz 200)
        add_test(NAME example_teleop_1khz COMMAND teleop_1khz 200)
        add_test(NAME example_aim_lesion COMMAND aim_lesion 12)
    endif()
endif()

if(SNAKEIK_BUILD_BENCH)
    # not a test: bench_exact ROBOT SET COUNT times the solvers and dumps their answers (see the file's header)
    add_executable(bench_exact bench/bench_exact.cpp)
    target_link_libraries(bench_exact PRIVATE snakeik::core)
    if(MSVC)
        target_compile_options(bench_exact PRIVATE /W4 /WX)
    else()
        target_compile_options(bench_exact PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror)
    endif()
    # teleop_rt STREAM HALF OUT: the 1 kHz teleoperation loop of benchmarks/bench_realtime.py (POSIX clocks)
    if(NOT WIN32)
        add_executable(teleop_rt bench/teleop_rt.cpp)
        target_link_libraries(teleop_rt PRIVATE snakeik::core)
        target_compile_options(teleop_rt PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror)
    endif()
endif()

if(SNAKEIK_INSTALL)
    install(TARGETS snakeik_core EXPORT snakeikTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
    install(DIRECTORY include/snakeik DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
    install(EXPORT snakeikTargets NAMESPACE snakeik:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/snakeik)
    configure_package_config_file(cmake/snakeikConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/snakeikConfig.cmake
        INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/snakeik)
    write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/snakeikConfigVersion.cmake
        COMPATIBILITY SameMinorVersion)
    install(FILES ${CMAKE_CURRENT_BINARY_DIR}/snakeikConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/snakeikConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/snakeik)
endif()
