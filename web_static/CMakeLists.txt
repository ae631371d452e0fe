# web_static: the browser dashboard (docs/dashboard.md). The server serves this folder as is
# (--static-dir web_static), so the ALL target `web_static` assembles the chart library into
# web_static/vendor/ (gitignored) from the pinned npm package (package.json / package-lock.json at
# the root). When node_modules/uplot is missing and npm exists it runs `npm ci` first.
# It then assembles the servable dashboard, only the files the page loads (no CMakeLists.txt,
# *.cmake), into <build>/web_static/dist, the folder scripts/run.sh serves.
# The copy runs on every build (it is cheap and copy_if_different keeps timestamps), so a plain
# `cmake --build` always leaves a servable folder.
add_custom_target(web_static ALL
  COMMAND ${CMAKE_COMMAND}
          -DPROJECT_ROOT=${PROJECT_SOURCE_DIR}
          -DVENDOR_DIR=${CMAKE_CURRENT_SOURCE_DIR}/vendor
          -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}
          -DDIST_DIR=${CMAKE_CURRENT_BINARY_DIR}/dist
          -P ${CMAKE_CURRENT_SOURCE_DIR}/assemble.cmake
  COMMENT "Assembling the dashboard (uPlot into web_static/vendor, the page into web_static/dist)"
  VERBATIM)
