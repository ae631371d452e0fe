# Copies the pinned uPlot build into web_static/vendor/ (run by the `web_static` target), then,
# when DIST_DIR is given, assembles the servable dashboard there: the page's own file types only
# (the server's allow-list, server/static_files.h kServedExtensions) and uPlot's licence.
# Inputs: PROJECT_ROOT (the repository root), VENDOR_DIR (destination), SOURCE_DIR (web_static/),
# DIST_DIR (optional: the assembled folder).
set(uplot_dist "${PROJECT_ROOT}/node_modules/uplot/dist")
set(uplot_files uPlot.iife.min.js uPlot.min.css)

if(NOT EXISTS "${uplot_dist}/uPlot.iife.min.js")
  find_program(NPM_EXECUTABLE npm)
  if(NOT NPM_EXECUTABLE)
    message(FATAL_ERROR "web_static: ${uplot_dist} is missing and npm is not installed. "
                        "Install Node.js + npm (scripts/install-deps.sh test), then run `npm ci` "
                        "in ${PROJECT_ROOT}.")
  endif()
  message(STATUS "web_static: node_modules/uplot missing, running npm ci in ${PROJECT_ROOT}")
  execute_process(COMMAND "${NPM_EXECUTABLE}" ci --no-audit --no-fund
                  WORKING_DIRECTORY "${PROJECT_ROOT}" RESULT_VARIABLE npm_rc)
  if(NOT npm_rc EQUAL 0 OR NOT EXISTS "${uplot_dist}/uPlot.iife.min.js")
    message(FATAL_ERROR "web_static: `npm ci` failed (${npm_rc}); the dashboard needs uPlot.")
  endif()
endif()

file(MAKE_DIRECTORY "${VENDOR_DIR}")
foreach(f IN LISTS uplot_files)
  execute_process(COMMAND "${CMAKE_COMMAND}" -E copy_if_different "${uplot_dist}/${f}"
                          "${VENDOR_DIR}/${f}" RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "web_static: could not copy ${f} into ${VENDOR_DIR}")
  endif()
endforeach()
# The library's licence travels with it.
if(EXISTS "${PROJECT_ROOT}/node_modules/uplot/LICENSE")
  execute_process(COMMAND "${CMAKE_COMMAND}" -E copy_if_different
                          "${PROJECT_ROOT}/node_modules/uplot/LICENSE" "${VENDOR_DIR}/uPlot.LICENSE")
endif()

if(DIST_DIR)
  # Rebuilt from scratch each time, so a file removed from web_static/ leaves the folder too.
  file(REMOVE_RECURSE "${DIST_DIR}")
  file(MAKE_DIRECTORY "${DIST_DIR}")
  set(served)
  foreach(ext html js mjs css svg png ico woff2)
    file(GLOB_RECURSE found RELATIVE "${SOURCE_DIR}" "${SOURCE_DIR}/*.${ext}")
    list(APPEND served ${found})
  endforeach()
  list(APPEND served vendor/uPlot.LICENSE)
  foreach(f IN LISTS served)
    if(EXISTS "${SOURCE_DIR}/${f}")
      get_filename_component(dir "${DIST_DIR}/${f}" DIRECTORY)
      file(MAKE_DIRECTORY "${dir}")
      file(COPY "${SOURCE_DIR}/${f}" DESTINATION "${dir}")
    endif()
  endforeach()
  if(NOT EXISTS "${DIST_DIR}/index.html" OR NOT EXISTS "${DIST_DIR}/vendor/uPlot.iife.min.js")
    message(FATAL_ERROR "web_static: the assembled dashboard in ${DIST_DIR} is incomplete")
  endif()
endif()
