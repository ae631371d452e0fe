# Warning, determinism and sanitizer flags shared by every target.
option(SHIPTWIN_WERROR "Treat warnings as errors" ON)
set(SHIPTWIN_SANITIZER "" CACHE STRING "'' | asan-ubsan | tsan")

add_library(shiptwin_flags INTERFACE)
target_compile_options(shiptwin_flags INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
  # Bit-identical results across builds of the same source (host and container): no FMA
  # contraction, no -march=native.
  -ffp-contract=off)
if(SHIPTWIN_WERROR)
  target_compile_options(shiptwin_flags INTERFACE -Werror)
endif()

# Sanitizer builds: -g1 (line tables, no type or variable information) is enough for the
# sanitizers' symbolised stack traces and compiles the Beast-heavy server sources about a fifth
# faster than -g; it comes after RelWithDebInfo's -g, so it wins.
if(SHIPTWIN_SANITIZER STREQUAL "asan-ubsan")
  set(_san -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  # g++ 12 under ASan at -O1 reports -Wmaybe-uninitialized inside libstdc++'s <regex> and
  # <functional> (a known false positive of the instrumented build); the Release build keeps it.
  target_compile_options(shiptwin_flags INTERFACE ${_san} -O1 -g1 -Wno-maybe-uninitialized)
  target_link_options(shiptwin_flags INTERFACE ${_san})
elseif(SHIPTWIN_SANITIZER STREQUAL "tsan")
  # g++ 12 warns that atomic_thread_fence is unsupported under TSan inside Boost 1.74 Asio
  # (a diagnostic about Boost's fences, not a race); -Wno-tsan keeps -Werror usable.
  set(_san -fsanitize=thread)
  target_compile_options(shiptwin_flags INTERFACE ${_san} -Wno-tsan -O1 -g1)
  target_link_options(shiptwin_flags INTERFACE ${_san})
elseif(NOT SHIPTWIN_SANITIZER STREQUAL "")
  message(FATAL_ERROR "unknown SHIPTWIN_SANITIZER '${SHIPTWIN_SANITIZER}'")
endif()
