// Exceptions out of OpenMP regions: the first is carried out and rethrown, later iterations are
// skipped, and a reduction over the iterations that ran is unaffected.

#include <catch2/catch.hpp>

#include <atomic>
#include <stdexcept>
#include <string>

#include "lti/parallel_errors.hpp"

using namespace rths;

TEST_CASE("ParallelErrors carries an exception thrown on iteration 37 of 1000 out of an OpenMP region", "[parallel_errors]") {
  lti::ParallelErrors errors;
  std::atomic<int> ran{0};
  long sum = 0;
#pragma omp parallel for num_threads(2) schedule(dynamic, 1) reduction(+ : sum)
  for (int i = 0; i < 1000; ++i)
    errors.Run([&] {
      ++ran;
      if (i == 37) throw std::runtime_error("iteration 37 failed");
      sum += i;
    });
  CHECK(errors.failed());
  CHECK_THROWS_WITH(errors.Rethrow(), "iteration 37 failed");
  // How many later iterations are skipped depends on the threads' timing (the other thread may run
  // all of its iterations before the failure is recorded): the one-thread case below pins it down.
  CHECK(ran.load() >= 1);
}

TEST_CASE("ParallelErrors keeps the first exception and skips every later iteration on one thread", "[parallel_errors]") {
  lti::ParallelErrors errors;
  int ran = 0;
#pragma omp parallel for num_threads(1) schedule(static)
  for (int i = 0; i < 1000; ++i)
    errors.Run([&] {
      ++ran;
      if (i >= 37) throw std::invalid_argument("iteration " + std::to_string(i));
    });
  CHECK(ran == 38);
  CHECK_THROWS_AS(errors.Rethrow(), std::invalid_argument);
  CHECK_THROWS_WITH(errors.Rethrow(), "iteration 37");
}

TEST_CASE("ParallelErrors leaves a region without exceptions and its reduction alone", "[parallel_errors]") {
  lti::ParallelErrors errors;
  long sum = 0;
#pragma omp parallel for num_threads(2) schedule(dynamic, 7) reduction(+ : sum)
  for (int i = 0; i < 1000; ++i) errors.Run([&] { sum += i; });
  CHECK_FALSE(errors.failed());
  CHECK_NOTHROW(errors.Rethrow());
  CHECK(sum == 999L * 1000L / 2L);
}

TEST_CASE("ParallelErrors carries a non-standard exception", "[parallel_errors]") {
  lti::ParallelErrors errors;
#pragma omp parallel for num_threads(2)
  for (int i = 0; i < 100; ++i)
    errors.Run([&] {
      if (i == 50) throw 42;
    });
  CHECK_THROWS_AS(errors.Rethrow(), int);
}
