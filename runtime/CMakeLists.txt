# Online side: model evaluation, allocation, control, I/O. Eigen, header-only JSON and Ipopt
# (the paper-faithful reference allocator); no Ceres. Every .cc below runtime/ is part of it.
file(GLOB_RECURSE FLOAT_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(float_runtime ${FLOAT_RUNTIME_SOURCES})
target_include_directories(float_runtime PUBLIC ${CMAKE_SOURCE_DIR})
# zlib and libzstd: the CSV reader reads compressed logs (.csv.gz, .csv.zst) directly.
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
target_link_libraries(float_runtime PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json PkgConfig::IPOPT
                      PRIVATE ZLIB::ZLIB PkgConfig::ZSTD Threads::Threads)
