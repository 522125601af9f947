# Benchmark programs (not run by CI): bench/<name>.cc -> build/bin/<name>. They print their
# figures and compare against a baseline measured in the same run.
file(GLOB FLOAT_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
foreach(src ${FLOAT_BENCHES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE float_ident float_sim float_runtime CLI11::CLI11)
  target_compile_definitions(${name} PRIVATE FLOAT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endforeach()
