# The web viewer template (viewer-template.html, embedded by the C++ into viewer.html) and the
# web tests of the outputs: the Khronos glTF validator, the animation as three.js plays it, and
# the viewer in headless Chromium. Added by the top-level CMakeLists.txt after the
# `transformable` target; sets TRANSFORMABLE_VIEWER_TEMPLATE in the parent scope (empty when
# node or npm is missing). The npm packages go to web/node_modules in the source tree.
find_program(TRANSFORMABLE_NODE node)
find_program(TRANSFORMABLE_NPM npm)
if(NOT TRANSFORMABLE_NODE OR NOT TRANSFORMABLE_NPM)
  message(WARNING "node or npm not found: no web viewer template and no web tests")
  set(TRANSFORMABLE_VIEWER_TEMPLATE "" PARENT_SCOPE)
  return()
endif()

set(web_dir ${CMAKE_CURRENT_SOURCE_DIR})
set(npm_stamp ${CMAKE_CURRENT_BINARY_DIR}/npm-ci.stamp)
set(viewer_template ${CMAKE_CURRENT_BINARY_DIR}/viewer-template.html)

add_custom_command(
  OUTPUT ${npm_stamp}
  COMMAND ${TRANSFORMABLE_NPM} ci --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${npm_stamp}
  WORKING_DIRECTORY ${web_dir}
  DEPENDS ${web_dir}/package.json ${web_dir}/package-lock.json
  COMMENT "Installing the web packages (npm ci in web/)"
  VERBATIM)

add_custom_command(
  OUTPUT ${viewer_template}
  COMMAND ${TRANSFORMABLE_NODE} build-viewer.mjs ${viewer_template}
  WORKING_DIRECTORY ${web_dir}
  DEPENDS ${web_dir}/build-viewer.mjs ${web_dir}/viewer/viewer.js ${web_dir}/viewer/viewer.css
          ${web_dir}/viewer/template.html ${npm_stamp}
  COMMENT "Building the viewer template"
  VERBATIM)
add_custom_target(viewer_template ALL DEPENDS ${viewer_template})
set(TRANSFORMABLE_VIEWER_TEMPLATE ${viewer_template} PARENT_SCOPE)

if(NOT TRANSFORMABLE_BUILD_TESTS)
  return()
endif()
# Testing for this directory even when it is added before the top level's enable_testing().
enable_testing()

# `ctest -L web`. One setup test makes the outputs of the six scenes; the checks need it.
set(web_scenes board-chair cylinder-toy car-robot truck-humanoid jeep-humanoid wuson-boxer)
set(web_out ${CMAKE_CURRENT_BINARY_DIR}/out)
add_test(NAME web_outputs
  COMMAND bash ${web_dir}/run-scenes.sh $<TARGET_FILE:transformable> ${CMAKE_SOURCE_DIR}/scenes ${web_out} ${web_scenes})
set_tests_properties(web_outputs PROPERTIES LABELS "web" FIXTURES_SETUP web_outputs TIMEOUT 900)

foreach(name IN LISTS web_scenes)
  set(dir ${web_out}/${name})
  add_test(NAME web_validate_${name}
    COMMAND ${TRANSFORMABLE_NODE} validate-gltf.mjs ${dir}/transformation.glb ${dir}/source.glb ${dir}/transformed.glb
    WORKING_DIRECTORY ${web_dir})
  add_test(NAME web_animation_${name}
    COMMAND ${TRANSFORMABLE_NODE} check-animation.mjs ${dir}
    WORKING_DIRECTORY ${web_dir})
  add_test(NAME web_viewer_${name}
    COMMAND ${TRANSFORMABLE_NODE} test-viewer.mjs ${dir}/viewer.html ${dir}/viewer.png
    WORKING_DIRECTORY ${web_dir})
  set_tests_properties(web_validate_${name} web_animation_${name} PROPERTIES
    LABELS "web" FIXTURES_REQUIRED web_outputs TIMEOUT 120)
  # One Chromium at a time on two cores.
  set_tests_properties(web_viewer_${name} PROPERTIES
    LABELS "web" FIXTURES_REQUIRED web_outputs TIMEOUT 120 RESOURCE_LOCK chromium)
endforeach()
