# Code shared by several stages. One library per area; each folder has a README.
foreach(area random runtime bus nn tasks data actors streaming plot stats python)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
