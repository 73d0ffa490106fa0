# Install rules (GNUInstallDirs) and the Debian package (CPack DEB).
#
#   cmake --install build --prefix P      P/bin/stagecap, P/bin/stagecapd,
#                                         P/share/stagecap/{config,proto,python,blender,models},
#                                         P/share/doc/stagecap, P/share/man, P/etc/stagecap/stagecapd.yaml,
#                                         P/lib/systemd/system/stagecapd.service
#   scripts/package.sh                    the .deb (prefix /usr: /etc, /lib/systemd/system)
#
# The executables find these files from their own location
# (libs/core/install_layout.h), so a prefix works wherever it is.
include(GNUInstallDirs)

set(STAGECAP_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/stagecap)

install(TARGETS stagecap stagecapd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY config/ DESTINATION ${STAGECAP_INSTALL_DATADIR}/config)
install(FILES proto/stagecap.proto DESTINATION ${STAGECAP_INSTALL_DATADIR}/proto)
install(PROGRAMS tools/python/stagecap_subscribe.py tools/python/push_detections.py
  DESTINATION ${STAGECAP_INSTALL_DATADIR}/python)
# The Blender live add-on (it finds ../proto/stagecap.proto from there).
install(FILES tools/blender/stagecap_live.py DESTINATION ${STAGECAP_INSTALL_DATADIR}/blender)
# The converted BlazePose models, when the build could fetch them (their
# reference outputs are for the conversion test only).
install(DIRECTORY ${STAGECAP_MODEL_DIR}/ DESTINATION ${STAGECAP_INSTALL_DATADIR}/models/mediapipe_pose
  OPTIONAL FILES_MATCHING PATTERN "*.onnx" PATTERN "npm" EXCLUDE)
file(GLOB STAGECAP_DOCS ${PROJECT_SOURCE_DIR}/docs/*.md)
install(FILES README.md ${STAGECAP_DOCS} DESTINATION ${CMAKE_INSTALL_DOCDIR})

# Files whose contents name installed paths (the unit's ExecStart, the
# config's data paths) are generated at install time, from the prefix of
# that install: one build serves `--prefix P` and the package's /usr.
install(CODE "
  set(STAGECAP_SOURCE_DIR \"${PROJECT_SOURCE_DIR}\")
  set(STAGECAP_STAGING_DIR \"${PROJECT_BINARY_DIR}/install_generated\")
  set(STAGECAP_BINDIR \"${CMAKE_INSTALL_BINDIR}\")
  set(STAGECAP_DATADIR \"${STAGECAP_INSTALL_DATADIR}\")
  set(STAGECAP_DOCDIR \"${CMAKE_INSTALL_DOCDIR}\")
  set(STAGECAP_MANDIR \"${CMAKE_INSTALL_MANDIR}\")
  set(STAGECAP_PACKAGE_VERSION \"${STAGECAP_PACKAGE_VERSION}\")")
install(SCRIPT cmake/install_generated.cmake)
install(FILES deploy/debian/lintian-overrides DESTINATION ${CMAKE_INSTALL_DATADIR}/lintian/overrides
  RENAME stagecap)

# --- The Debian package (scripts/package.sh: cpack -G DEB).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME stagecap)
set(CPACK_PACKAGE_VENDOR "stagecap developers")
set(CPACK_PACKAGE_CONTACT "stagecap developers <stagecap-dev@lists.stagecap.org>")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "real-time markerless multi-camera motion capture")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_PACKAGE_RELEASE ${STAGECAP_DEB_RELEASE})
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION video)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://stagecap.org")
# The extended description (CPack puts the summary above it as the synopsis).
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
  "stagecap segments the actor's clothing in every calibrated GigE Vision or\n\
USB camera view with a lighting-invariant graph cut, fits an articulated\n\
Sums-of-Gaussians body model to all views at once, fuses 2D joint\n\
detections (BlazePose) and streams the skeleton live over ZeroMQ.\n\
.\n\
This package contains the capture daemon stagecapd with its systemd unit,\n\
the stagecap command-line tool (calibration, simulation, tracking,\n\
evaluation, recording), the example configurations, the stream's protobuf\n\
schema, the Python subscriber and the converted BlazePose models.")
# Runtime dependencies from the executables' shared libraries (dpkg-shlibdeps).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# adduser: the postinst creates the daemon's user (deb-systemd-helper's
# init-system-helpers is essential).
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser")
# The demo's motion clip, the fake GigE camera, the Python subscriber.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS
  "assimp-testmodels, python3, python3-zmq, python3-protobuf, protobuf-compiler")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "aravis-tools, blender")
# Maintainer scripts (the daemon's user, the unit enabled but not started)
# and the conffile list; CONTROL_STRICT_PERMISSION gives them Debian's modes.
configure_file(deploy/debian/conffiles ${PROJECT_BINARY_DIR}/debian/conffiles COPYONLY)
foreach(script postinst prerm postrm)
  configure_file(deploy/debian/${script} ${PROJECT_BINARY_DIR}/debian/${script} COPYONLY)
endforeach()
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
  ${PROJECT_BINARY_DIR}/debian/conffiles ${PROJECT_BINARY_DIR}/debian/postinst
  ${PROJECT_BINARY_DIR}/debian/prerm ${PROJECT_BINARY_DIR}/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
