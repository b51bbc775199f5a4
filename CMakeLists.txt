# The Python extension snakeik._core, built by scikit-build-core (pyproject.toml): the C++ core in cpp/ plus the
# nanobind bindings in bindings/.  The core alone builds without Python: cmake -S cpp -B build.
cmake_minimum_required(VERSION 3.18...3.31)
project(snakeik_python LANGUAGES NONE)

# A clear word when there is no C++ compiler (CMake's own message names a cache variable).
include(CheckLanguage)
check_language(CXX)
if(NOT CMAKE_CXX_COMPILER)
    message(FATAL_ERROR
        "snakeik builds its compiled core (snakeik._core) from C++17 sources and found no C++ compiler. "
        "Install one (Debian/Ubuntu: apt-get install g++; macOS: xcode-select --install; Windows: Visual Studio "
        "Build Tools), or install a prebuilt wheel.")
endif()
enable_language(CXX)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 8)
    message(FATAL_ERROR "snakeik needs a C++17 compiler: GCC >= 8 (found ${CMAKE_CXX_COMPILER_VERSION})")
endif()

if(NOT SKBUILD)
    message(WARNING "This file builds the Python extension (pip install .); for the C++ library alone: cmake -S cpp -B build")
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module ${SKBUILD_SABI_COMPONENT})
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
    OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

set(SNAKEIK_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(SNAKEIK_BUILD_EXAMPLES OFF CACHE BOOL "" FORCE)
set(SNAKEIK_INSTALL OFF CACHE BOOL "" FORCE)
add_subdirectory(cpp)

# STABLE_ABI: one abi3 wheel for CPython >= 3.12 (ignored for 3.10/3.11, which get their own wheels)
nanobind_add_module(_core STABLE_ABI NB_STATIC bindings/core.cpp)
target_link_libraries(_core PRIVATE snakeik::core)
if(NOT MSVC)
    target_compile_options(_core PRIVATE -Wall -Wextra -Werror)
endif()
install(TARGETS _core LIBRARY DESTINATION snakeik)
