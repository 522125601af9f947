# The world: physical truth shared by the bench simulator and the flight simulator.
file(GLOB_RECURSE FLOAT_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(float_sim ${FLOAT_SIM_SOURCES})
target_include_directories(float_sim PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(float_sim PUBLIC float_runtime)
