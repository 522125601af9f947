# Offline identification: bench logs to model files (Ceres). Every .cc below ident/.
file(GLOB_RECURSE FLOAT_IDENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(float_ident ${FLOAT_IDENT_SOURCES})
target_include_directories(float_ident PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(float_ident PUBLIC float_runtime float_sim Ceres::ceres OpenSSL::Crypto)
# zlib: the CRC-32 of Crazyflie uSD logs (ident/flightlog/cfusd.cc).
find_package(ZLIB REQUIRED)
target_link_libraries(float_ident PRIVATE ZLIB::ZLIB)
