#pragma once
// Replaces the global operator new/delete to count heap allocations, for the real-time proofs.
// Include in exactly ONE translation unit of a test executable (it defines the global operators).
// Build that executable without NDEBUG and with EIGEN_RUNTIME_NO_MALLOC so Eigen's own check is live.
#include <Eigen/Core>

#include <atomic>
#include <cstdlib>
#include <new>

namespace tumblegrasp::test {
inline std::atomic<long> g_allocations{0};
inline std::atomic<bool> g_counting{false};
inline thread_local bool t_counting = false;  ///< allocations_in_this_thread: this thread's only

inline void count_allocation() {
  if (g_counting.load(std::memory_order_relaxed) || t_counting) g_allocations.fetch_add(1, std::memory_order_relaxed);
}

inline void* counted_alloc(std::size_t n) {
  count_allocation();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
inline void* counted_alloc_aligned(std::size_t n, std::align_val_t a) {
  count_allocation();
  const std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}

/// Heap allocations made by f, with Eigen's malloc assertion armed.
template <class F>
long allocations_in(F&& f) {
  g_allocations = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  g_counting = true;
  f();
  g_counting = false;
  Eigen::internal::set_is_malloc_allowed(true);
  return g_allocations.load();
}

/// Heap allocations made by f in the calling thread alone, while other threads may allocate (e.g. a
/// worker the real-time side must not wait for). Eigen's malloc assertion is global, so it is not
/// armed here. Call it from one thread at a time. Under AddressSanitizer the replaced operators
/// below are not defined (ASan's own take their place; libraries that free through function
/// pointers to the operators then mismatch): kCountsAllocations is false and this returns 0.
template <class F>
long allocations_in_this_thread(F&& f) {
  g_allocations = 0;
  t_counting = true;
  f();
  t_counting = false;
  return g_allocations.load();
}
}  // namespace tumblegrasp::test

#if defined(__SANITIZE_ADDRESS__)
#define TUMBLEGRASP_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TUMBLEGRASP_TEST_ASAN 1
#endif
#endif

namespace tumblegrasp::test {
#ifdef TUMBLEGRASP_TEST_ASAN
inline constexpr bool kCountsAllocations = false;
#else
inline constexpr bool kCountsAllocations = true;
#endif
}  // namespace tumblegrasp::test

#ifndef TUMBLEGRASP_TEST_ASAN
void* operator new(std::size_t n) {
  return tumblegrasp::test::counted_alloc(n);
}
void* operator new[](std::size_t n) {
  return tumblegrasp::test::counted_alloc(n);
}
void* operator new(std::size_t n, std::align_val_t a) {
  return tumblegrasp::test::counted_alloc_aligned(n, a);
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return tumblegrasp::test::counted_alloc_aligned(n, a);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
#endif  // TUMBLEGRASP_TEST_ASAN
