# float-ident: every cli/ident_*.cc registers its subcommands (FLT_REGISTER_COMMAND).
file(GLOB FLOAT_IDENT_CMDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ident_*.cc)
add_executable(float-ident float_ident_main.cc common.cc ${FLOAT_IDENT_CMDS})
target_link_libraries(float-ident PRIVATE float_ident float_sim CLI11::CLI11)
# Other executables: cli/<name>/main.cc ... -> build/bin/<name> (e.g. float-sim).
file(GLOB FLOAT_OTHER_TOOLS CONFIGURE_DEPENDS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/float-*)
foreach(dir ${FLOAT_OTHER_TOOLS})
  if(IS_DIRECTORY ${dir})
    get_filename_component(tool ${dir} NAME)
    file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*.cc)
    add_executable(${tool} ${srcs} common.cc)
    # float_px4: the PX4 DDS link (float-sim sitl, float-runtime --link dds).
    target_link_libraries(${tool} PRIVATE float_ident float_sim float_runtime float_px4 CLI11::CLI11)
  endif()
endforeach()
