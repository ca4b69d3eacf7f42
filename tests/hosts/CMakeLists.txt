# Hosts.*: pipelines and network profiles across network namespaces (root; skipped, exit 77,
# without it). Domains 214..219.
add_test(NAME Hosts.NetworkProfiles
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/network_profiles_test.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
          ${CMAKE_BINARY_DIR}/test-logs/hosts-network-profiles 215)
set_tests_properties(Hosts.NetworkProfiles PROPERTIES LABELS hosts TIMEOUT ${HIPODE_TIMEOUT_240} SKIP_RETURN_CODE 77)
add_test(NAME Hosts.PipelineOverLossyLinks
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hosts_test.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
          ${CMAKE_BINARY_DIR}/test-logs/hosts-pipeline)
set_tests_properties(Hosts.PipelineOverLossyLinks PROPERTIES LABELS hosts TIMEOUT ${HIPODE_TIMEOUT_600} SKIP_RETURN_CODE 77)
