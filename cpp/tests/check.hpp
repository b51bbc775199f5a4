// A minimal test harness: CHECK / CHECK_NEAR record failures, main() of each test file returns the count.
#pragma once

#include <cmath>
#include <cstdio>

namespace snakeik_test {
inline int& failures() {
    static int count = 0;
    return count;
}
inline int& checks() {
    static int count = 0;
    return count;
}
inline void near(double got, double want, double tol, const char* expr, const char* file, int line) {
    ++checks();
    if (!(std::fabs(got - want) <= tol)) {
        ++failures();
        std::printf("%s:%d: CHECK_NEAR(%s) failed: got %.17g, want %.17g (tol %.3g)\n", file, line, expr, got, want,
                    tol);
    }
}
inline void truth(bool ok, const char* expr, const char* file, int line) {
    ++checks();
    if (!ok) {
        ++failures();
        std::printf("%s:%d: CHECK(%s) failed\n", file, line, expr);
    }
}
inline int report(const char* name) {
    std::printf("%s: %d checks, %d failed\n", name, checks(), failures());
    return failures() == 0 ? 0 : 1;
}
}  // namespace snakeik_test

#define CHECK(expr) snakeik_test::truth(static_cast<bool>(expr), #expr, __FILE__, __LINE__)
#define CHECK_NEAR(got, want, tol) snakeik_test::near((got), (want), (tol), #got, __FILE__, __LINE__)
