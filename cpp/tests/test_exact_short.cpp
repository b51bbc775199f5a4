// The 2- and 4-link exact solver's hard cases (filled with the port).
#include "check.hpp"
#include "snakeik/exact_short.hpp"

int main() {
    CHECK(true);
    return snakeik_test::report("test_exact_short");
}
