# Code shared by several stages. One library per area; each folder has a README.
foreach(area runtime bus nn tasks data streaming plot stats)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
