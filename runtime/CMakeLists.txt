# Online side: model evaluation, allocation, control, I/O. Eigen, header-only JSON and Ipopt
# (the paper-faithful reference allocator); no Ceres. Every .cc below runtime/ is part of it,
# except runtime/io/px4/ (the PX4 DDS link, library float_px4 below, the only DDS user).
file(GLOB_RECURSE FLOAT_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(FILTER FLOAT_RUNTIME_SOURCES EXCLUDE REGEX "/runtime/io/px4/")
if(NOT FLOAT_WITH_IPOPT)
  list(FILTER FLOAT_RUNTIME_SOURCES EXCLUDE REGEX "/runtime/alloc/ipopt_allocator\\.cc$")
endif()
add_library(float_runtime ${FLOAT_RUNTIME_SOURCES})
target_include_directories(float_runtime PUBLIC ${CMAKE_SOURCE_DIR})
# zlib and libzstd: the CSV reader reads compressed logs (.csv.gz, .csv.zst) directly.
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
target_link_libraries(float_runtime PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                      PRIVATE ZLIB::ZLIB PkgConfig::ZSTD Threads::Threads)
if(FLOAT_WITH_IPOPT)
  target_link_libraries(float_runtime PUBLIC PkgConfig::IPOPT)
else()
  target_compile_definitions(float_runtime PRIVATE FLOAT_NO_IPOPT=1)
endif()

# The PX4 uXRCE-DDS link (Fast-DDS 2.9 from Debian libfastrtps-dev): message codec, frame
# conversions, the runtime's VehicleLink and the flight-stack peer float-sim sitl plays.
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
file(GLOB FLOAT_PX4_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/io/px4/*.cc)
add_library(float_px4 ${FLOAT_PX4_SOURCES})
target_include_directories(float_px4 PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(float_px4 PUBLIC Eigen3::Eigen PRIVATE fastrtps fastcdr)
