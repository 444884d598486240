cmake_minimum_required(VERSION 3.25)
project(parvis VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Fast parallel embedded-vision kernels with a power-aware run-time manager")

option(PARVIS_BUILD_TESTS "Build the GoogleTest unit tests" ON)
option(PARVIS_BUILD_BENCHMARKS "Build the Google Benchmark comparisons in bench/ (needs OpenCV)" OFF)
option(PARVIS_OPENCV_ORACLE "Build tests that use OpenCV as an independent oracle" ON)
option(PARVIS_WERROR "Treat compiler warnings as errors" OFF)
set(PARVIS_SANITIZE "" CACHE STRING "Sanitizers, e.g. address,undefined (empty = none)")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Threads REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(hwy REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)  # calibration files (io only)
find_package(tinyxml2 REQUIRED)  # calibration files (io only)

# GStreamer (video input and output, parvis::video): on by default where pkg-config finds it;
# OFF gives a build without it (the ARM cross build), where `parvis run` refuses video inputs.
find_package(PkgConfig QUIET)
set(parvis_gst_default OFF)
if(PkgConfig_FOUND)
  pkg_check_modules(GST QUIET IMPORTED_TARGET gstreamer-1.0>=1.18 gstreamer-base-1.0 gstreamer-app-1.0
                    gstreamer-video-1.0)
  if(GST_FOUND)
    set(parvis_gst_default ON)
  endif()
endif()
option(PARVIS_WITH_GSTREAMER "Build parvis::video (GStreamer input/output) and the CLI's video options"
       ${parvis_gst_default})
if(PARVIS_WITH_GSTREAMER AND NOT GST_FOUND)
  message(FATAL_ERROR "PARVIS_WITH_GSTREAMER is ON but pkg-config finds no gstreamer-1.0, "
                      "gstreamer-base-1.0, gstreamer-app-1.0 and gstreamer-video-1.0 (scripts/install-deps.sh "
                      "installs them); configure with -DPARVIS_WITH_GSTREAMER=OFF to build without")
endif()

# Warnings for our own targets only (third-party headers are SYSTEM includes).
add_library(parvis_warnings INTERFACE)
# -Wno-missing-field-initializers: options structs are filled with designated initialisers
# that rely on default member initialisers (`{.num_workers = 4}`); GCC 12 warns on those.
target_compile_options(parvis_warnings INTERFACE -Wall -Wextra -Wno-missing-field-initializers
                       $<$<BOOL:${PARVIS_WERROR}>:-Werror>)
if(PARVIS_SANITIZE)
  add_compile_options(-fsanitize=${PARVIS_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${PARVIS_SANITIZE})
endif()

# parvis_module(NAME SOURCES... [DEPS ...] [PRIVATE_DEPS ...]) -> target parvis_NAME, alias parvis::NAME
function(parvis_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(parvis_${name} ${M_SOURCES})
  add_library(parvis::${name} ALIAS parvis_${name})
  set_target_properties(parvis_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME parvis_${name})
  target_include_directories(parvis_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(parvis_${name} PUBLIC ${M_DEPS} PRIVATE ${M_PRIVATE_DEPS}
                        $<BUILD_INTERFACE:parvis_warnings>)
  target_compile_features(parvis_${name} PUBLIC cxx_std_20)
  set_property(GLOBAL APPEND PROPERTY PARVIS_MODULES parvis_${name})
endfunction()

# ---- modules: core <- io; core <- kernels (stereo, features, geometry, detect) <- tools;
# runtime <- core. Only the modules that read or write image files depend on io. ----
parvis_module(core
  SOURCES src/core/status.cc src/core/image.cc src/core/convert.cc src/core/file_write.cc
          src/core/executor.cc src/core/simd.cc src/core/file_read.cc src/core/message_text.cc
          src/core/json_limits.cc src/core/resize.cc src/core/calibration.cc
  DEPS Threads::Threads
  PRIVATE_DEPS hwy::hwy)

# Image files: one codec per file (src/io/png.cc, jpeg.cc, pnm.cc, pfm.cc) behind the dispatch in
# src/io/image_io.cc. The only module that links an image library. Also the calibration files
# (OpenCV FileStorage YAML/XML, ROS camera_info) and the PLY point-cloud writer.
parvis_module(io
  SOURCES src/io/image_io.cc src/io/png.cc src/io/jpeg.cc src/io/pnm.cc src/io/pfm.cc
          src/io/calibration_file.cc src/io/point_cloud.cc
  DEPS parvis::core
  PRIVATE_DEPS PNG::PNG JPEG::JPEG yaml-cpp tinyxml2::tinyxml2)

parvis_module(stereo
  SOURCES src/stereo/block_match_ref.cc src/stereo/evaluation.cc src/stereo/cvf.cc
          src/stereo/cvf_ref.cc
          src/stereo/ssd.cc src/stereo/ssd_ref.cc src/stereo/lr_check.cc
          src/stereo/rectify.cc src/stereo/rectify_ref.cc src/stereo/depth.cc
  DEPS parvis::core
  PRIVATE_DEPS parvis::io nlohmann_json::nlohmann_json hwy::hwy)

parvis_module(features
  SOURCES src/features/harris.cc src/features/harris_ref.cc
  DEPS parvis::core
  PRIVATE_DEPS hwy::hwy)
# The fast path and the reference must evaluate the response with the same roundings.
set_source_files_properties(src/features/harris.cc src/features/harris_ref.cc
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

parvis_module(geometry
  SOURCES src/geometry/homography.cc src/geometry/homography_ref.cc
          src/geometry/homography_solver.cc src/geometry/registration.cc
          src/geometry/registration_verify.cc src/geometry/feature_detect.cc
          src/geometry/feature_match.cc
          src/geometry/matches_csv.cc src/geometry/repeatability.cc
  DEPS parvis::core parvis::features
  PRIVATE_DEPS hwy::hwy Eigen3::Eigen)
# The SIMD scoring and the reference scoring must round identically (no FMA contraction).
set_source_files_properties(src/geometry/homography.cc src/geometry/homography_ref.cc
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# The INRIA people SVM (data/models/), embedded into the detect library so `parvis detect` works
# without the source tree.
set(PARVIS_HOG_MODEL_HEADER ${PROJECT_BINARY_DIR}/generated/parvis_hog_people_default.h)
add_custom_command(OUTPUT ${PARVIS_HOG_MODEL_HEADER}
  COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/data/models/hog_people_default_64x128.txt
          -DOUT=${PARVIS_HOG_MODEL_HEADER} -DNAME=kHogPeopleDefault -DNAMESPACE=parvis::hog_embedded
          -P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/data/models/hog_people_default_64x128.txt
          ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  COMMENT "Embedding data/models/hog_people_default_64x128.txt")

parvis_module(detect
  SOURCES src/detect/hog_model.cc src/detect/hog_blocks.cc src/detect/hog_schedule.cc
          src/detect/hog_detect.cc src/detect/hog_group.cc src/detect/hog_ref.cc
          src/detect/detection_eval.cc
          ${PARVIS_HOG_MODEL_HEADER}
  DEPS parvis::core
  PRIVATE_DEPS hwy::hwy)
target_include_directories(parvis_detect PRIVATE ${PROJECT_BINARY_DIR}/generated)
# -O3 vectorises the per-block vertical sums and the resize rows (bench_hog: see docs/hog.md).
set_source_files_properties(src/detect/hog_blocks.cc PROPERTIES COMPILE_OPTIONS $<$<CONFIG:Release>:-O3>)

# Built-in simulated platforms, embedded into the runtime library.
set(PARVIS_PLATFORM_HEADER ${PROJECT_BINARY_DIR}/generated/parvis_platform_xeon_phi.h)
add_custom_command(OUTPUT ${PARVIS_PLATFORM_HEADER}
  COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/data/platforms/xeon-phi.json
          -DOUT=${PARVIS_PLATFORM_HEADER} -DNAME=kXeonPhiJson -P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/data/platforms/xeon-phi.json ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  COMMENT "Embedding data/platforms/xeon-phi.json")

parvis_module(runtime
  SOURCES src/runtime/cpufreq.cc src/runtime/power_sensor.cc src/runtime/simulator.cc
          src/runtime/platform_file.cc src/runtime/model.cc src/runtime/manager.cc src/runtime/scenario.cc
          src/runtime/policy.cc src/runtime/clock.cc src/runtime/pacer.cc src/runtime/target.cc
          ${PARVIS_PLATFORM_HEADER}
  DEPS parvis::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json Eigen3::Eigen)
target_include_directories(parvis_runtime PRIVATE ${PROJECT_BINARY_DIR}/generated)

# The managed real-time loop: frames, kernel adapters, pacing, trace sinks, the machine. The one
# module that depends on both the runtime and the kernels (the runtime includes no kernel).
parvis_module(pipeline
  SOURCES src/pipeline/frame.cc src/pipeline/colormap.cc src/pipeline/overlay.cc
          src/pipeline/disparity_kernel.cc
          src/pipeline/cvf_kernel.cc src/pipeline/ssd_kernel.cc src/pipeline/harris_kernel.cc
          src/pipeline/hog_kernel.cc src/pipeline/registration_kernel.cc
          src/pipeline/trace_sink.cc src/pipeline/machine.cc src/pipeline/paced_loop.cc
          src/pipeline/rectifying_kernel.cc
  DEPS parvis::runtime parvis::stereo parvis::features parvis::geometry parvis::detect
  PRIVATE_DEPS parvis::io nlohmann_json::nlohmann_json)

# Video through GStreamer: sources (files, V4L2, RTSP, descriptions), stereo splitting and
# pairing, the writer. Frames are pipeline::FrameView planes; no kernel is used here.
if(PARVIS_WITH_GSTREAMER)
  parvis_module(video
    SOURCES src/video/gst_util.cc src/video/video_source.cc src/video/stereo_source.cc
            src/video/video_writer.cc
    DEPS parvis::core parvis::pipeline
    PRIVATE_DEPS PkgConfig::GST)
endif()

get_property(parvis_modules GLOBAL PROPERTY PARVIS_MODULES)
add_library(parvis INTERFACE)
add_library(parvis::parvis ALIAS parvis)
target_link_libraries(parvis INTERFACE ${parvis_modules})

# ---- CLI ----
# The frame-loop pieces of `parvis run` / `parvis demo` (pipelines, frame reader, pacing loop,
# trace, plot): a tools-only library (not installed) so their unit tests can link them. It is
# the one place that depends on both the runtime and the kernels.
add_library(parvis_cli_run STATIC tools/parvis/pipeline.cc tools/parvis/stereo_methods.cc
            tools/parvis/kernel_targets.cc tools/parvis/plot.cc tools/parvis/run/frame_source.cc
            $<IF:$<BOOL:${PARVIS_WITH_GSTREAMER}>,tools/parvis/run/video_input.cc,tools/parvis/run/video_input_none.cc>)
target_include_directories(parvis_cli_run PUBLIC ${PROJECT_SOURCE_DIR}/tools/parvis)
target_link_libraries(parvis_cli_run PUBLIC parvis::parvis nlohmann_json::nlohmann_json
                      PRIVATE parvis_warnings)

add_executable(parvis_cli tools/parvis/main.cc tools/parvis/cli_common.cc
               tools/parvis/cmd_eval.cc
               tools/parvis/cmd_stereo.cc tools/parvis/cmd_rtm.cc
               tools/parvis/cmd_rtm_platform.cc tools/parvis/cmd_rtm_evaluate.cc
               tools/parvis/rtm_scenario.cc tools/parvis/cmd_run.cc tools/parvis/cmd_demo.cc
               tools/parvis/cmd_harris.cc tools/parvis/cmd_homography.cc
               tools/parvis/cmd_detect.cc tools/parvis/cmd_bench.cc
               tools/parvis/bench/bench_tables.cc tools/parvis/bench/bench_inputs.cc)
target_compile_definitions(parvis_cli PRIVATE PARVIS_VERSION="${PROJECT_VERSION}"
                           PARVIS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(parvis_cli PROPERTIES OUTPUT_NAME parvis)
# The command files parse arguments and print; the work they start is in the libraries, which
# keep their own flags. With CLI11 and nlohmann/json (header-only) in every one they were the
# longest compile steps of CI: cmd_harris.cc 14.5 s at -O3, 9.8 s at -O1; 28 s / 17 s in the
# ASan build at -O1 / -O0 (GCC 12, this 2-vCPU VM; a precompiled header of the two did not
# help: 160 s against 144 s for the target). So the CLI and its tests build at -O1 in Release
# and -O0 in the sanitizer build (RelWithDebInfo).
set(PARVIS_CLI_OPT $<$<CONFIG:Release>:-O1> $<$<CONFIG:RelWithDebInfo>:-O0>)
target_compile_options(parvis_cli PRIVATE ${PARVIS_CLI_OPT})
target_include_directories(parvis_cli PRIVATE ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(parvis_cli PRIVATE parvis_cli_run parvis::parvis CLI11::CLI11
                      nlohmann_json::nlohmann_json parvis_warnings)
# `parvis calibrate` (tools/parvis/cmd_calibrate.cc): chessboard calibration is OpenCV's calib3d,
# linked into the CLI only, and only when found; the library stays OpenCV-free.
option(PARVIS_CALIBRATE "Build `parvis calibrate` when OpenCV's calib3d is found" ON)
if(PARVIS_CALIBRATE)
  find_package(OpenCV QUIET COMPONENTS core imgproc calib3d)
  if(OpenCV_FOUND)
    target_sources(parvis_cli PRIVATE tools/parvis/cmd_calibrate.cc)
    target_compile_definitions(parvis_cli PRIVATE PARVIS_HAVE_CALIBRATE)
    target_include_directories(parvis_cli SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
    target_link_libraries(parvis_cli PRIVATE opencv_core opencv_imgproc opencv_calib3d)
  else()
    message(STATUS "OpenCV calib3d not found: `parvis calibrate` is not built")
  endif()
endif()

# ---- install + find_package(parvis) ----
install(TARGETS parvis ${parvis_modules} EXPORT parvisTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS parvis_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/parvis DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT parvisTargets NAMESPACE parvis:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/parvis)
configure_package_config_file(cmake/parvisConfig.cmake.in
  ${PROJECT_BINARY_DIR}/parvisConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/parvis)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/parvisConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/parvisConfig.cmake ${PROJECT_BINARY_DIR}/parvisConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/parvis)

# ---- GStreamer elements (gst/) ----
option(PARVIS_BUILD_GST_PLUGIN "Build the GStreamer elements (libgstparvis.so)" ${PARVIS_WITH_GSTREAMER})
if(PARVIS_BUILD_GST_PLUGIN)
  if(NOT PARVIS_WITH_GSTREAMER)
    message(FATAL_ERROR "PARVIS_BUILD_GST_PLUGIN needs PARVIS_WITH_GSTREAMER")
  endif()
  add_subdirectory(gst)
endif()

# ---- Python module (python/, docs/python.md) ----
# On by default where pybind11, the interpreter's headers and numpy are found. Debian's
# pybind11-dev and python3-numpy are for Debian's interpreter, so that is the one looked for
# first (a pyenv or venv python3 earlier on PATH has no numpy); -DPython3_EXECUTABLE= overrides.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3 AND NOT CMAKE_CROSSCOMPILING)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
set(parvis_python_default OFF)
if(NOT CMAKE_CROSSCOMPILING)
  find_package(Python3 QUIET COMPONENTS Interpreter Development.Module NumPy)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG QUIET)
    if(pybind11_FOUND)
      set(parvis_python_default ON)
    endif()
  endif()
endif()
option(PARVIS_BUILD_PYTHON "Build the Python module (pybind11)" ${parvis_python_default})
if(PARVIS_BUILD_PYTHON)
  if(NOT parvis_python_default)
    message(FATAL_ERROR "PARVIS_BUILD_PYTHON is ON but pybind11, the Python headers or numpy were "
                        "not found (scripts/install-deps.sh installs pybind11-dev python3-dev "
                        "python3-numpy)")
  endif()
  add_subdirectory(python)
endif()

# ---- tests ----
if(PARVIS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  # The evaluation data outside the repository. The tests that need it skip with one message
  # when the folder is absent (tests/data/README.md); the rest run on the committed fixtures.
  set(PARVIS_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
      "Folder of the shared evaluation data (tests that need it skip when it is absent)")
  # parvis_test(NAME SOURCES... DEPS ...)
  function(parvis_test name)
    cmake_parse_arguments(T "" "" "SOURCES;DEPS" ${ARGN})
    add_executable(${name} ${T_SOURCES})
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/tests)
    target_link_libraries(${name} PRIVATE ${T_DEPS} GTest::gtest GTest::gtest_main parvis_warnings)
    # The test code itself only sets up inputs and compares: -O1 halves its compile time (GCC 12:
    # image_io_test.cc 25.4 s at -O3, 12.9 s at -O1) while the libraries under test keep their
    # own flags. No IEEE result depends on the level (ISO mode: no FMA contraction).
    target_compile_options(${name} PRIVATE $<$<CONFIG:Release>:-O1>)
    target_compile_definitions(${name} PRIVATE
      PARVIS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      PARVIS_SHARED_DATA_DIR="${PARVIS_SHARED_DATA_DIR}"
      PARVIS_CLI_PATH="$<TARGET_FILE:parvis_cli>")
    # Cross builds: the tests start the CLI through the emulator CTest runs them with (its
    # words joined by spaces; test_util.h splits them again).
    if(CMAKE_CROSSCOMPILING_EMULATOR)
      list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " emulator_words)
      target_compile_definitions(${name} PRIVATE PARVIS_CLI_EMULATOR="${emulator_words}")
    endif()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
  endfunction()

  parvis_test(core_tests
    SOURCES src/core/status_test.cc src/core/image_test.cc src/core/convert_test.cc
            src/core/executor_test.cc src/core/file_read_test.cc src/core/file_write_test.cc
            src/core/resize_test.cc
    DEPS parvis::core)
  parvis_test(io_tests SOURCES src/io/image_io_test.cc src/io/calibration_file_test.cc
    DEPS parvis::io PNG::PNG JPEG::JPEG)
  parvis_test(stereo_tests
    SOURCES src/stereo/block_match_ref_test.cc src/stereo/evaluation_test.cc src/stereo/cvf_test.cc
            src/stereo/ssd_test.cc src/stereo/rectify_test.cc
    DEPS parvis::stereo parvis::io)
  parvis_test(features_tests SOURCES src/features/harris_test.cc
    DEPS parvis::features parvis::io hwy::hwy)
  parvis_test(geometry_tests
    SOURCES src/geometry/homography_test.cc src/geometry/registration_test.cc
            src/geometry/matches_csv_test.cc src/geometry/repeatability_test.cc
    DEPS parvis::geometry parvis::io hwy::hwy)
  parvis_test(detect_tests SOURCES src/detect/hog_test.cc src/detect/hog_model_test.cc
            src/detect/detection_eval_test.cc
    DEPS parvis::detect parvis::io hwy::hwy)
  parvis_test(dispatch_tests SOURCES tests/simd_dispatch_test.cc DEPS parvis::parvis hwy::hwy)
  parvis_test(runtime_tests
    SOURCES src/runtime/cpufreq_test.cc src/runtime/power_sensor_test.cc
            src/runtime/simulator_test.cc src/runtime/simulator_events_test.cc
            src/runtime/simulator_platforms_test.cc src/runtime/model_test.cc src/runtime/manager_test.cc
            src/runtime/target_test.cc src/runtime/policy_test.cc src/runtime/pacer_test.cc
    DEPS parvis::runtime)
  if(PARVIS_BUILD_GST_PLUGIN)
    parvis_test(gst_elements_tests SOURCES tests/gst_elements_test.cc
      DEPS parvis::pipeline parvis::io PkgConfig::GST)
    add_dependencies(gst_elements_tests gstparvis parvis_cli)
    target_compile_definitions(gst_elements_tests PRIVATE
      PARVIS_GST_PLUGIN_DIR="$<TARGET_FILE_DIR:gstparvis>")
  endif()
  parvis_test(cli_tests SOURCES tests/cli_test.cc tests/cli_stereo_test.cc tests/cli_ssd_test.cc
              tests/cli_calib_test.cc DEPS parvis::io nlohmann_json::nlohmann_json)
  add_dependencies(cli_tests parvis_cli)
  parvis_test(cli_rtm_tests SOURCES tests/cli_rtm_evaluate_test.cc DEPS nlohmann_json::nlohmann_json)
  add_dependencies(cli_rtm_tests parvis_cli)
  target_compile_options(cli_tests PRIVATE ${PARVIS_CLI_OPT})
  parvis_test(cli_harris_tests SOURCES tests/cli_harris_test.cc tests/cli_bench_test.cc DEPS parvis::io nlohmann_json::nlohmann_json)
  add_dependencies(cli_harris_tests parvis_cli)
  target_compile_options(cli_harris_tests PRIVATE ${PARVIS_CLI_OPT})
  parvis_test(cli_homography_tests SOURCES tests/cli_homography_test.cc DEPS parvis::io nlohmann_json::nlohmann_json)
  add_dependencies(cli_homography_tests parvis_cli)
  target_compile_options(cli_homography_tests PRIVATE ${PARVIS_CLI_OPT})
  parvis_test(cli_detect_tests SOURCES tests/cli_detect_test.cc DEPS parvis::io nlohmann_json::nlohmann_json)
  add_dependencies(cli_detect_tests parvis_cli)
  target_compile_options(cli_detect_tests PRIVATE ${PARVIS_CLI_OPT})
  parvis_test(cli_run_tests SOURCES tests/cli_run_test.cc tests/cli_hostile_test.cc DEPS parvis::io nlohmann_json::nlohmann_json)
  add_dependencies(cli_run_tests parvis_cli)
  target_compile_options(cli_run_tests PRIVATE ${PARVIS_CLI_OPT})
  parvis_test(run_unit_tests
    SOURCES tools/parvis/run/frame_source_test.cc tools/parvis/pipeline_test.cc
            tools/parvis/plot_test.cc
    DEPS parvis_cli_run)
  parvis_test(pipeline_tests
    SOURCES src/pipeline/paced_loop_test.cc src/pipeline/kernels_test.cc
            src/pipeline/machine_test.cc
    DEPS parvis::pipeline parvis::io)
  if(PARVIS_WITH_GSTREAMER)
    parvis_test(video_tests SOURCES src/video/video_test.cc DEPS parvis::video)
    # The CLI on encoded Middlebury frames; it encodes them with GStreamer itself.
    parvis_test(cli_video_tests SOURCES tests/cli_video_test.cc
                DEPS parvis::io parvis::video PkgConfig::GST nlohmann_json::nlohmann_json)
    add_dependencies(cli_video_tests parvis_cli)
    target_compile_options(cli_video_tests PRIVATE ${PARVIS_CLI_OPT})
  endif()
  if(PARVIS_BUILD_PYTHON)
    # The module's tests (python/tests, pytest): one CTest test, after the C++ ones it compares
    # against (the CLI among them).
    add_test(NAME python_tests
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests)
    set_tests_properties(python_tests PROPERTIES TIMEOUT 600
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PARVIS_CLI=$<TARGET_FILE:parvis_cli>;PARVIS_SHARED_DATA_DIR=${PARVIS_SHARED_DATA_DIR};PARVIS_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  endif()
  if(PARVIS_OPENCV_ORACLE)
    # calib3d for the rectification oracle; without it the image oracles still build.
    find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs calib3d)
    set(oracle_sources tests/opencv_oracle_test.cc tests/resize_oracle_test.cc)
    if(OpenCV_FOUND)
      list(APPEND oracle_sources tests/rectify_oracle_test.cc)
    else()
      find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs)
    endif()
    if(OpenCV_FOUND)
      parvis_test(oracle_tests SOURCES ${oracle_sources}
        DEPS parvis::io parvis::stereo ${OpenCV_LIBS})
      target_include_directories(oracle_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
      if(TARGET opencv_calib3d AND PARVIS_CALIBRATE)
        # The `parvis calibrate` test runs the CLI.
        target_compile_definitions(oracle_tests PRIVATE PARVIS_HAVE_CALIBRATE
                                   $<$<BOOL:${PARVIS_WITH_GSTREAMER}>:PARVIS_HAVE_VIDEO>)
        add_dependencies(oracle_tests parvis_cli)
      endif()
    else()
      message(WARNING "OpenCV not found: oracle tests skipped")
    endif()
  endif()
endif()

# ---- benchmarks (never run by the tests) ----
if(PARVIS_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d features2d objdetect ximgproc)
  function(parvis_bench name)
    add_executable(${name} ${ARGN})
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
    target_include_directories(${name} SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
    target_link_libraries(${name} PRIVATE parvis::parvis benchmark::benchmark ${OpenCV_LIBS}
                          parvis_warnings)
    target_compile_definitions(${name} PRIVATE
      PARVIS_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  endfunction()
  parvis_bench(bench_executor bench/executor_bench.cc)
  parvis_bench(bench_stereo_cvf bench/stereo_cvf_bench.cc)
  parvis_bench(bench_stereo_ssd bench/stereo_ssd_bench.cc)
  parvis_bench(bench_harris bench/harris_bench.cc)
  parvis_bench(bench_homography bench/homography_bench.cc)
  parvis_bench(bench_hog bench/hog_bench.cc)
  parvis_bench(bench_hog_oracle bench/hog_opencv_oracle.cc)
  parvis_bench(bench_rtm bench/rtm_bench.cc)
  parvis_bench(bench_rectify bench/rectify_bench.cc)
  # Python binding overhead: the C++ calls and the module's, in one process (embedded Python).
  if(PARVIS_BUILD_PYTHON)
    parvis_bench(bench_binding bench/binding_bench.cc)
    find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Embed)
    target_link_libraries(bench_binding PRIVATE pybind11::embed Python3::Python)
    add_dependencies(bench_binding parvis_python)
    target_compile_definitions(bench_binding PRIVATE PARVIS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                               PARVIS_PYTHON_DIR="${PROJECT_BINARY_DIR}/python")
  endif()
endif()

# ---- fuzzers (libFuzzer; the `fuzz` preset, clang only; docs/fuzzing.md) ----
option(PARVIS_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang + libFuzzer)" OFF)
if(PARVIS_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PARVIS_BUILD_FUZZERS needs clang (libFuzzer); use `cmake --preset fuzz`")
  endif()
  # The libraries must carry the coverage instrumentation libFuzzer steers by; only the fuzz
  # executables link libFuzzer's main (-fsanitize=fuzzer).
  if(NOT PARVIS_SANITIZE MATCHES "fuzzer-no-link")
    message(FATAL_ERROR "PARVIS_BUILD_FUZZERS needs PARVIS_SANITIZE to hold fuzzer-no-link "
                        "(it is \"${PARVIS_SANITIZE}\"); use `cmake --preset fuzz`")
  endif()
  add_custom_target(parvis_fuzzers)
  # parvis_fuzzer(NAME [SOURCES ...] DEPS ...) -> executable fuzz_NAME from fuzz/fuzz_NAME.cc
  function(parvis_fuzzer name)
    cmake_parse_arguments(F "" "" "SOURCES;DEPS" ${ARGN})
    add_executable(fuzz_${name} fuzz/fuzz_${name}.cc ${F_SOURCES})
    target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/fuzz
                               ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/tools/parvis)
    target_link_libraries(fuzz_${name} PRIVATE ${F_DEPS} parvis_warnings)
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(parvis_fuzzers fuzz_${name})
  endfunction()
  # Where a parser lives in its own file, the target compiles that file instead of linking its
  # module: the SIMD kernels beside it (CVF, SSD, homography scoring, Harris, the CLI pipelines)
  # are the slowest compiles of the sanitizer build and no parser calls them.
  parvis_fuzzer(png DEPS parvis::io)
  parvis_fuzzer(jpeg DEPS parvis::io)
  parvis_fuzzer(pnm DEPS parvis::io)
  parvis_fuzzer(platform_json DEPS parvis::runtime)
  parvis_fuzzer(meta_json SOURCES src/stereo/evaluation.cc
                DEPS parvis::io nlohmann_json::nlohmann_json)
  parvis_fuzzer(target_schedule DEPS parvis::runtime)
  parvis_fuzzer(matches_csv SOURCES src/geometry/matches_csv.cc DEPS parvis::core)
  parvis_fuzzer(hog_model DEPS parvis::detect)
  parvis_fuzzer(annotations_csv SOURCES src/detect/detection_eval.cc DEPS parvis::core)
  parvis_fuzzer(sysfs DEPS parvis::runtime)
  parvis_fuzzer(opencv_calibration DEPS parvis::io)
  parvis_fuzzer(ros_camera_info DEPS parvis::io)
endif()
