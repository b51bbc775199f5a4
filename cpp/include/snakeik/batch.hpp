// The batch: a loop over the one-target function, optionally split over threads.
//
// A batch of N items is cut into `threads` contiguous blocks, one std::thread each (the calling thread
// takes the first block); each item is processed by exactly the one-item function, so item i of a batch
// equals a call on item i alone, bit for bit, whatever the thread count.
#pragma once

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace snakeik {

// Items per thread below which extra threads are not started (a thread start costs ~20-50 us).
inline constexpr std::size_t kMinItemsPerThread = 2048;

// Threads to use for `count` items when `threads` were asked for (0: one per hardware thread).
inline std::size_t thread_count(std::size_t count, std::size_t threads) noexcept {
    if (threads == 0) threads = std::max<std::size_t>(1, std::thread::hardware_concurrency());
    const std::size_t useful = std::max<std::size_t>(1, count / kMinItemsPerThread);
    return std::max<std::size_t>(1, std::min(threads, useful));
}

// Calls body(i) for every i in [0, count).  `body` must not throw and must only write item i's outputs.
template <class Body>
void parallel_for(std::size_t count, std::size_t threads, const Body& body) {
    const std::size_t t = thread_count(count, threads);
    if (t <= 1) {
        for (std::size_t i = 0; i < count; ++i) body(i);
        return;
    }
    const std::size_t block = (count + t - 1) / t;
    auto run = [&body, count, block](std::size_t k) {
        const std::size_t lo = k * block, hi = std::min(count, lo + block);
        for (std::size_t i = lo; i < hi; ++i) body(i);
    };
    std::vector<std::thread> pool;
    pool.reserve(t - 1);
    for (std::size_t k = 1; k < t; ++k) pool.emplace_back(run, k);
    run(0);
    for (auto& th : pool) th.join();
}

// Calls range(lo, hi) once per block of [0, count): `count` cut into contiguous blocks of at least
// `min_items` items, one thread each (the calling thread takes the first), at most `threads` (0: one per
// hardware thread).  For bodies that keep scratch memory per block.  `range` must not throw.
template <class Range>
void parallel_ranges(std::size_t count, std::size_t threads, std::size_t min_items, const Range& range) {
    if (threads == 0) threads = std::max<std::size_t>(1, std::thread::hardware_concurrency());
    const std::size_t useful = std::max<std::size_t>(1, count / std::max<std::size_t>(1, min_items));
    const std::size_t t = std::max<std::size_t>(1, std::min(threads, useful));
    if (t <= 1) {
        range(std::size_t{0}, count);
        return;
    }
    const std::size_t block = (count + t - 1) / t;
    auto run = [&range, count, block](std::size_t k) {
        const std::size_t lo = std::min(count, k * block), hi = std::min(count, lo + block);
        range(lo, hi);
    };
    std::vector<std::thread> pool;
    pool.reserve(t - 1);
    for (std::size_t k = 1; k < t; ++k) pool.emplace_back(run, k);
    run(0);
    for (auto& th : pool) th.join();
}

}  // namespace snakeik
