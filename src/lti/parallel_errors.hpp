#pragma once
/// @file
/// Exceptions out of an OpenMP region. An exception that leaves a parallel region calls
/// std::terminate, so every region runs its body through ParallelErrors and rethrows after it.

#include <atomic>
#include <exception>
#include <mutex>
#include <utility>

namespace rths::lti {

/// Keeps the first exception thrown by the iterations of a parallel region and rethrows it once
/// the region has ended:
/// @code
/// ParallelErrors errors;
/// #pragma omp parallel for
/// for (int i = 0; i < n; ++i) errors.Run([&] { out[i] = Work(i); });
/// errors.Rethrow();
/// @endcode
/// Once an iteration has failed the later ones return at once (their results are never used).
/// Thread-safe: Run may be called from any thread of the region.
class ParallelErrors {
 public:
  /// Runs `body()` unless an earlier iteration failed; an exception it throws is kept (the
  /// first one only) instead of leaving the region.
  template <class Body>
  void Run(Body&& body) noexcept {
    if (failed_.load(std::memory_order_acquire)) return;
    try {
      std::forward<Body>(body)();
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!first_) first_ = std::current_exception();
      failed_.store(true, std::memory_order_release);
    }
  }
  /// True once an iteration has thrown.
  bool failed() const { return failed_.load(std::memory_order_acquire); }
  /// Rethrows the kept exception, if any. Call it after the region, from one thread.
  void Rethrow() const {
    if (first_) std::rethrow_exception(first_);
  }

 private:
  std::atomic<bool> failed_{false};
  std::mutex mutex_;
  std::exception_ptr first_;
};

}  // namespace rths::lti
