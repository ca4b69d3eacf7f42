# Type support for both vendors, generated from the same IDL at build time.
#   hipode_idl_fastdds : fastddsgen (no -typeobject: Cyclone rejects Fast's TYPE_INFORMATION)
#   hipode_idl_cyclone : idlc (XCDR1, @final types)
# Generated code lands in the build tree, never in git. Include it as
# <fastdds/hipode.h> / <cyclone/hipode.h>.

set(HIPODE_IDL ${CMAKE_CURRENT_SOURCE_DIR}/hipode.idl)
set(GEN ${CMAKE_CURRENT_BINARY_DIR}/generated)

set(FAST_OUT ${GEN}/fastdds)
set(FAST_SOURCES ${FAST_OUT}/hipode.cxx ${FAST_OUT}/hipodePubSubTypes.cxx)
add_custom_command(
  OUTPUT ${FAST_SOURCES} ${FAST_OUT}/hipode.h ${FAST_OUT}/hipodePubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${FAST_OUT}
  COMMAND ${FASTDDSGEN} -replace -d ${FAST_OUT} ${HIPODE_IDL}
  DEPENDS ${HIPODE_IDL}
  COMMENT "fastddsgen hipode.idl"
  VERBATIM)
add_library(hipode_idl_fastdds STATIC ${FAST_SOURCES})
target_include_directories(hipode_idl_fastdds PUBLIC ${GEN})
target_link_libraries(hipode_idl_fastdds PUBLIC fastrtps fastcdr)
set_target_properties(hipode_idl_fastdds PROPERTIES POSITION_INDEPENDENT_CODE ON)  # in libhipode_capi.so too

set(CYC_OUT ${GEN}/cyclone)
add_custom_command(
  OUTPUT ${CYC_OUT}/hipode.c ${CYC_OUT}/hipode.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CYC_OUT}
  COMMAND ${IDLC} -x final -o ${CYC_OUT} ${HIPODE_IDL}
  DEPENDS ${HIPODE_IDL}
  COMMENT "idlc hipode.idl"
  VERBATIM)
add_library(hipode_idl_cyclone STATIC ${CYC_OUT}/hipode.c)
target_include_directories(hipode_idl_cyclone PUBLIC ${GEN})
target_link_libraries(hipode_idl_cyclone PUBLIC CycloneDDS::ddsc)
set_target_properties(hipode_idl_cyclone PROPERTIES POSITION_INDEPENDENT_CODE ON)  # in libhipode_capi.so too
