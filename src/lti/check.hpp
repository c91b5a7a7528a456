#pragma once
/// @file
/// Always-on internal invariant checks (STYLE.md: they abort with file and line).

#include <cstdio>
#include <cstdlib>

/// Aborts with file and line when an internal invariant does not hold. Not for user input.
#define RTHS_CHECK(condition)                                                              \
  do {                                                                                     \
    if (!(condition)) {                                                                    \
      std::fprintf(stderr, "%s:%d: internal check failed: %s\n", __FILE__, __LINE__, #condition); \
      std::abort();                                                                        \
    }                                                                                      \
  } while (false)
