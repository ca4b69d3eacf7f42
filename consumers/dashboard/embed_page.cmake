# Writes OUT, a C++ file defining hipode::dashboard::page::kIndexHtml, kDashboardJs and
# kDashboardCss from the files of page/ (run by consumers/CMakeLists.txt at build time, so the
# binary needs no file at run time).
set(delimiter "hipode_page")
set(text "// Generated from consumers/dashboard/page/ by embed_page.cmake: edit those files.\nnamespace hipode::dashboard::page {\n")
foreach(pair "kIndexHtml;index.html" "kDashboardJs;dashboard.js" "kDashboardCss;dashboard.css")
  list(GET pair 0 symbol)
  list(GET pair 1 file)
  file(READ "${PAGE_DIR}/${file}" content)
  string(FIND "${content}" ")${delimiter}\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "${PAGE_DIR}/${file} contains )${delimiter}\" and cannot be embedded as a raw string")
  endif()
  string(APPEND text "extern const char ${symbol}[] = R\"${delimiter}(${content})${delimiter}\";\n")
endforeach()
string(APPEND text "}  // namespace hipode::dashboard::page\n")
file(WRITE "${OUT}.tmp" "${text}")
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
