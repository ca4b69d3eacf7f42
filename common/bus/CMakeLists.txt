# hipode_bus: one pub/sub API (bus.hpp) over Fast DDS and Cyclone DDS (and in-process, for stages
# of one process), and the stream accounting built on it (stream.hpp). Both vendors link into
# every user.
find_package(OpenSSL REQUIRED)  # DDS Security's files are checked before a vendor reads them
add_library(hipode_bus STATIC
  bus.cpp
  qos.cpp
  fastdds_backend.cpp
  cyclone_backend.cpp
  inprocess_backend.cpp
  digest.cpp
  validate.cpp
  stream.cpp
  dims_check.cpp
  cli.cpp
  pattern.cpp
  status.cpp
  security.cpp)
target_include_directories(hipode_bus PUBLIC ${PROJECT_SOURCE_DIR}/common)
target_compile_definitions(hipode_bus PRIVATE HIPODE_DEFAULT_QOS_DIR="${PROJECT_SOURCE_DIR}/deploy/qos")
target_link_libraries(hipode_bus
  PUBLIC spdlog::spdlog CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE hipode_idl_fastdds hipode_idl_cyclone yaml-cpp xxhash::xxhash OpenSSL::Crypto)
target_compile_options(hipode_bus PRIVATE ${HIPODE_WARNINGS})
# Position-independent: the Python door's libhipode_capi.so links it (common/python). The bus moves
# bytes, it computes no floats, so no result depends on this.
set_target_properties(hipode_bus PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Cyclone DDS loads its security plugins by path (bus/cyclone_backend.cpp).
find_path(HIPODE_CYCLONE_SECURITY_DIR libdds_security_auth.so
  PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE} /usr/lib
  NO_DEFAULT_PATH)
if(HIPODE_CYCLONE_SECURITY_DIR)
  set_source_files_properties(cyclone_backend.cpp PROPERTIES
    COMPILE_DEFINITIONS HIPODE_CYCLONE_SECURITY_DIR="${HIPODE_CYCLONE_SECURITY_DIR}")
else()
  message(WARNING "Cyclone DDS security plugins not found: Cyclone participants cannot use --security")
endif()
