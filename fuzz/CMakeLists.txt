# libFuzzer harnesses for the parsers that read untrusted bytes: Net F/T RDT datagrams, serial
# F/T and actuator frames, thrust-stand exports, the canonical CSV reader, the model file and
# the PX4 DDS payloads (runtime/io/px4/px4_msgs: every incoming message type).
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
  ${CMAKE_SOURCE_DIR}/ident/sensors/actuator_link.cc
  ${CMAKE_SOURCE_DIR}/ident/sensors/io_fd.cc
  ${CMAKE_SOURCE_DIR}/ident/import/stand_table.cc
  ${CMAKE_SOURCE_DIR}/ident/import/stand_import.cc
  ${CMAKE_SOURCE_DIR}/ident/io/bench_log.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/csv_table.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/atomic_file.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/json_text.cc
  ${CMAKE_SOURCE_DIR}/runtime/model/model_file.cc
  ${CMAKE_SOURCE_DIR}/runtime/model/polynomial.cc
  ${CMAKE_SOURCE_DIR}/runtime/io/px4/px4_msgs.cc)
target_include_directories(float_fuzz_parsers PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_options(float_fuzz_parsers PRIVATE ${FLOAT_FUZZ_FLAGS})
target_link_libraries(float_fuzz_parsers PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen)
foreach(name rdt_record serial_frame stand_import csv_table model_file px4_msgs)
  add_executable(fuzz_${name} ${name}_fuzz.cc)
  target_compile_options(fuzz_${name} PRIVATE ${FLOAT_FUZZ_FLAGS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${name} PRIVATE float_fuzz_parsers)
endforeach()
add_custom_target(fuzz_all DEPENDS fuzz_rdt_record fuzz_serial_frame fuzz_stand_import fuzz_csv_table fuzz_model_file fuzz_px4_msgs)
