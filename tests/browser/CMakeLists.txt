# Browser test of the live view (label `browser`): svnav-drive --sim --serve in the background,
# the page in Debian's headless Chromium driven by playwright-core, then svnav-view over its log (npm; scripts/install-deps.sh
# installs it into SVNAV_NODE_MODULES, by default ~/.cache/svnav/node/node_modules). The full
# suite (cmake/SvnavFullSuite.cmake) requires chromium, node and playwright-core.
find_program(SVNAV_NODE node PATHS /usr/bin NO_DEFAULT_PATH)
find_program(SVNAV_CHROMIUM chromium PATHS /usr/bin NO_DEFAULT_PATH)
if(DEFINED ENV{SVNAV_NODE_DIR})
  set(_node_dir "$ENV{SVNAV_NODE_DIR}")
elseif(DEFINED ENV{XDG_CACHE_HOME})
  set(_node_dir "$ENV{XDG_CACHE_HOME}/svnav/node")
else()
  set(_node_dir "$ENV{HOME}/.cache/svnav/node")
endif()
set(SVNAV_NODE_MODULES "${_node_dir}/node_modules" CACHE PATH
    "node_modules holding playwright-core for the browser test")

set(missing "")
if(NOT SVNAV_NODE)
  string(APPEND missing "node ")
endif()
if(NOT SVNAV_CHROMIUM)
  string(APPEND missing "chromium ")
endif()
if(NOT EXISTS "${SVNAV_NODE_MODULES}/playwright-core/package.json")
  string(APPEND missing "playwright-core (in ${SVNAV_NODE_MODULES}) ")
endif()
if(NOT TARGET svnav-drive OR NOT TARGET svnav-view)
  string(APPEND missing "svnav-drive and svnav-view (SVNAV_BUILD_APPS) ")
endif()
if(missing)
  set_property(GLOBAL PROPERTY SVNAV_BROWSER_TEST_MISSING "${missing}")
  message(STATUS "svnav: browser test left out, missing: ${missing}")
  return()
endif()

add_test(NAME browser/live_view
         COMMAND ${SVNAV_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/live_view_test.cjs
                 --drive $<TARGET_FILE:svnav-drive> --view $<TARGET_FILE:svnav-view> --out ${CMAKE_CURRENT_BINARY_DIR}/live_view
                 --modules ${SVNAV_NODE_MODULES} --chromium ${SVNAV_CHROMIUM})
set_tests_properties(browser/live_view PROPERTIES LABELS "browser;apps" TIMEOUT 120)
