# Man pages generated from each program's --help by help2man (Debian package
# help2man), when it is found: calib-task(1), calib-sim(1), calib-ground(1) and
# one page per calib-ground subcommand (calib-ground-paper(1), ...), built with
# the programs (target calib_man_pages) and installed in share/man/man1. The
# help is read through a wrapper that names the program as it is installed
# (argv[0] without the build path) and shows the installed data directories
# where the build tree's help shows the source tree's (the defaults an
# installed program really has, calib/common/build_info.hpp).
find_program(HELP2MAN_EXECUTABLE help2man)
if(NOT HELP2MAN_EXECUTABLE)
  message(STATUS "help2man not found: no man pages (Debian: apt-get install help2man)")
  return()
endif()

set(CALIB_MAN_DIR ${CMAKE_BINARY_DIR}/man)
# Every page's SEE ALSO: the other pages and the installed documentation.
set(CALIB_FULL_DOCDIR ${CMAKE_INSTALL_PREFIX}/${CALIB_DOCDIR})
configure_file(${CMAKE_CURRENT_LIST_DIR}/man/calib.h2m.in ${CALIB_MAN_DIR}/calib.h2m @ONLY)
set(CALIB_MAN_PAGES)
# calib_man_page(PAGE TARGET "SUBCOMMAND" "one-line description")
function(calib_man_page page target sub description)
  set(wrapper ${CALIB_MAN_DIR}/bin/${page})
  file(GENERATE OUTPUT ${wrapper}
       CONTENT "#!/bin/bash\nset -o pipefail\n( exec -a ${target} \"$<TARGET_FILE:${target}>\" ${sub} \"$@\" ) | sed \\\n  -e 's#${CMAKE_SOURCE_DIR}/sim/scenarios#${CMAKE_INSTALL_FULL_DATADIR}/calib/scenarios#g' \\\n  -e 's#${CMAKE_SOURCE_DIR}/config#${CMAKE_INSTALL_FULL_DATADIR}/calib/config#g'\n"
       FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  set(out ${CALIB_MAN_DIR}/${page}.1)
  add_custom_command(OUTPUT ${out}
    COMMAND ${HELP2MAN_EXECUTABLE} --no-info --version-string=${PROJECT_VERSION} --name=${description}
            --include=${CALIB_MAN_DIR}/calib.h2m --output=${out} ${wrapper}
    DEPENDS ${target} ${CALIB_MAN_DIR}/calib.h2m
    COMMENT "man page ${page}(1)" VERBATIM)
  set(CALIB_MAN_PAGES ${CALIB_MAN_PAGES} ${out} PARENT_SCOPE)
endfunction()

calib_man_page(calib-task calib-task "" "the flight calibration task: refines C_EK from star tracker, GPS and marker centroids over DDS")
calib_man_page(calib-sim calib-sim "" "the simulator: plays a scenario variant over DDS to calib-task, in lock-step")
calib_man_page(calib-ground calib-ground "" "the ground tool of the camera / star-tracker calibration")
calib_man_page(calib-ground-paper calib-ground paper "reproduce one of the paper's tables, ours next to theirs")
calib_man_page(calib-ground-montecarlo calib-ground montecarlo "Monte Carlo of a scenario file with every estimator")
calib_man_page(calib-ground-convergence calib-ground convergence "one variant's onboard convergence with +-3 sigma from P")
calib_man_page(calib-ground-export calib-ground export "write one simulated variant as a data set, truth included")
calib_man_page(calib-ground-solve calib-ground solve "calibrate from a data set: theta_hat, C_EK, covariance, residuals, outliers")
calib_man_page(calib-ground-campaign calib-ground campaign "tracking a moving misalignment over a multi-day campaign, every onboard method against the smoother")
calib_man_page(calib-ground-faults calib-ground faults "fault campaign: the flight task with each fault of a scenario's [faults] section")
if(TARGET calib_ground_dds)
  calib_man_page(calib-ground-monitor calib-ground monitor "the DDS monitor and logger of the calibration rig")
  calib_man_page(calib-ground-record calib-ground record "record a rig run from DDS as a data set that replays it bit for bit")
endif()
add_custom_target(calib_man_pages ALL DEPENDS ${CALIB_MAN_PAGES})
install(FILES ${CALIB_MAN_PAGES} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
