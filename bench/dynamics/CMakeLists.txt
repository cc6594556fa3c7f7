tumblegrasp_add_benchmark(bench_dynamics SOURCES bench_dynamics.cpp LIBS tumblegrasp::dynamics)

# Optional reference benchmark against DART on the same model (docs/dart-comparison.md,
# scripts/bench-dart.sh). Needs Debian's libdart-dev + libdart-utils-urdf-dev
# (scripts/install-deps.sh --with-dart).
option(TUMBLEGRASP_BENCH_DART "Build bench_dynamics_dart, the side-by-side DART benchmark" OFF)
if(TUMBLEGRASP_BENCH_DART)
  find_package(DART 6.10 CONFIG COMPONENTS utils-urdf)
  if(DART_FOUND)
    tumblegrasp_add_benchmark(bench_dynamics_dart SOURCES bench_dynamics_dart.cpp
                              LIBS tumblegrasp::dynamics dart dart-utils-urdf)
  else()
    message(WARNING "TUMBLEGRASP_BENCH_DART is ON but DART (component utils-urdf) was not found: "
                    "bench_dynamics_dart is not built. Install it with scripts/install-deps.sh --with-dart.")
  endif()
endif()
