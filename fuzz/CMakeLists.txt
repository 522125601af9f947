# libFuzzer harnesses for the parsers that read untrusted bytes: Net F/T RDT datagrams, serial
# F/T and actuator frames, thrust-stand exports, flight logs of other vehicles (NanoBench and
# generic CSV, Crazyflie uSD, PX4 ULog), the canonical CSV reader (whole and streaming,
# with the streaming steady-state extraction), the model file, the channel-role
# comments, the plant file, the vehicle parameters and trajectory CSV, and the PX4 payloads.
# Built only with clang and -DFLOAT_FUZZ=ON (see scripts/fuzz.sh). The parser sources are
# compiled here with coverage instrumentation instead of linking the project libraries, so the
# fuzz build does not depend on (or compile) Ceres code.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "FLOAT_FUZZ needs clang (libFuzzer); fuzz targets skipped")
  return()
endif()
# The root adds GCC-only -Wno-restrict; clang must not fail on it.
set(FLOAT_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g -Wno-unknown-warning-option)
add_library(float_fuzz_parsers STATIC
  ${CMAKE_SOURCE_DIR}/ident/sensors/ft_sensor.cc
  ${CMAKE_SOURCE_DIR}/ident/sensors/netft_rdt.cc
  ${CMAKE_SOURCE_DIR}/ident/sensors/bota_serial.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/actuator_link.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/io_fd.cc
  ${CMAKE_SOURCE_DIR}/ident/import/stand_table.cc
  ${CMAKE_SOURCE_DIR}/ident/import/stand_import.cc
  ${CMAKE_SOURCE_DIR}/ident/flightlog/frames.cc
  ${CMAKE_SOURCE_DIR}/ident/flightlog/streams.cc
  ${CMAKE_SOURCE_DIR}/ident/flightlog/flight_import.cc
  ${CMAKE_SOURCE_DIR}/ident/flightlog/nanobench.cc
  ${CMAKE_SOURCE_DIR}/ident/flightlog/cfusd.cc
  ${CMAKE_SOURCE_DIR}/ident/flightlog/ulog_reader.cc
  ${CMAKE_SOURCE_DIR}/ident/flightlog/ulog.cc
  ${CMAKE_SOURCE_DIR}/ident/flightlog/generic.cc
  ${CMAKE_SOURCE_DIR}/ident/io/progress.cc
  ${CMAKE_SOURCE_DIR}/ident/diagnose/roles.cc
  ${CMAKE_SOURCE_DIR}/ident/io/bench_log.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/csv_table.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/csv_reader.cc
  ${CMAKE_SOURCE_DIR}/ident/steady.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/atomic_file.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/json_text.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/json_locate.cc
  ${CMAKE_SOURCE_DIR}/sim/plant/plant_file.cc
  ${CMAKE_SOURCE_DIR}/runtime/airframe/airframe.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/json_fields.cc
  ${CMAKE_SOURCE_DIR}/runtime/model/model_file.cc
  ${CMAKE_SOURCE_DIR}/runtime/model/polynomial.cc
  ${CMAKE_SOURCE_DIR}/runtime/loop/reference.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/px4/px4_msgs.cc
  ${CMAKE_SOURCE_DIR}/runtime/control/vehicle_params.cc)
target_include_directories(float_fuzz_parsers PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_options(float_fuzz_parsers PRIVATE ${FLOAT_FUZZ_FLAGS})
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
target_link_libraries(float_fuzz_parsers PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen ZLIB::ZLIB PkgConfig::ZSTD
                      Threads::Threads)
# Every fuzz/<name>_fuzz.cc is a harness fuzz_<name>; scripts/fuzz.sh runs them all.
file(GLOB FLOAT_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cc)
set(FLOAT_FUZZ_HARNESSES)
foreach(src ${FLOAT_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_fuzz$" "" name ${name})
  list(APPEND FLOAT_FUZZ_HARNESSES ${name})
endforeach()
foreach(name ${FLOAT_FUZZ_HARNESSES})
  add_executable(fuzz_${name} ${name}_fuzz.cc)
  target_compile_options(fuzz_${name} PRIVATE ${FLOAT_FUZZ_FLAGS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${name} PRIVATE float_fuzz_parsers)
endforeach()
list(TRANSFORM FLOAT_FUZZ_HARNESSES PREPEND fuzz_ OUTPUT_VARIABLE FLOAT_FUZZ_TARGETS)
add_custom_target(fuzz_all DEPENDS ${FLOAT_FUZZ_TARGETS})
