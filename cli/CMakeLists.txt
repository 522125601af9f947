if(NOT FLOAT_RUNTIME_ONLY)
# float-ident: every cli/ident_*.cc registers its subcommands (FLT_REGISTER_COMMAND).
file(GLOB FLOAT_IDENT_CMDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ident_*.cc)
add_executable(float-ident float_ident_main.cc common.cc ${FLOAT_IDENT_CMDS})
target_link_libraries(float-ident PRIVATE float_ident float_sim CLI11::CLI11)
# Other executables: cli/<name>/main.cc ... -> build/bin/<name> (e.g. float-sim).
file(GLOB FLOAT_OTHER_TOOLS CONFIGURE_DEPENDS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/float-*)
foreach(dir ${FLOAT_OTHER_TOOLS})
  # float-runtime goes on the vehicle: it links the runtime and the simulator link, never
  # float_ident (Ceres); see below.
  if(IS_DIRECTORY ${dir} AND NOT dir MATCHES "/float-runtime$")
    get_filename_component(tool ${dir} NAME)
    file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*.cc)
    add_executable(${tool} ${srcs} common.cc)
    # float_px4: the PX4 DDS link (float-sim sitl, float-runtime --link dds).
    target_link_libraries(${tool} PRIVATE float_ident float_sim float_runtime float_px4 CLI11::CLI11)
  endif()
endforeach()
endif()
# The vehicle binary: runtime + sim (in-process simulator link, scenarios), no Ceres.
file(GLOB FLOAT_RUNTIME_CLI_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/float-runtime/*.cc)
add_executable(float-runtime ${FLOAT_RUNTIME_CLI_SRCS} common.cc)
target_link_libraries(float-runtime PRIVATE float_sim float_runtime CLI11::CLI11)
# --link dds: the PX4 DDS link when its library is part of the build (runtime/io/px4).
if(TARGET float_px4)
  target_link_libraries(float-runtime PRIVATE float_px4)
  target_compile_definitions(float-runtime PRIVATE FLOAT_HAVE_PX4=1)
endif()
