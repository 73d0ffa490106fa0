# Run by `cmake --install` (and CPack's staging install): the files whose
# contents name installed paths, for this install's prefix. Set before:
# STAGECAP_SOURCE_DIR, STAGECAP_STAGING_DIR, STAGECAP_BINDIR,
# STAGECAP_DATADIR, STAGECAP_DOCDIR, STAGECAP_MANDIR (relative to the prefix),
# STAGECAP_PACKAGE_VERSION.
#
# The prefix /usr (the package) keeps its configuration in /etc (as
# GNUInstallDirs does) and its unit in /lib/systemd/system (Debian 12's
# systemdsystemunitdir); any other prefix P keeps both under P, so that
# removing P removes everything (libs/core/install_layout.cc agrees).
set(prefix "${CMAKE_INSTALL_PREFIX}")
if(prefix STREQUAL "/usr")
  set(etc_dir "/etc")
  set(unit_dir "/lib/systemd/system")
else()
  set(etc_dir "${prefix}/etc")
  set(unit_dir "${prefix}/lib/systemd/system")
endif()
# GNUInstallDirs' variables may be given absolute.
foreach(v BINDIR DATADIR DOCDIR MANDIR)
  if(IS_ABSOLUTE "${STAGECAP_${v}}")
    set(${v}_FULL "${STAGECAP_${v}}")
  else()
    set(${v}_FULL "${prefix}/${STAGECAP_${v}}")
  endif()
endforeach()
set(BIN_DIR "${BINDIR_FULL}")
set(DATA_DIR "${DATADIR_FULL}")
set(DOC_DIR "${DOCDIR_FULL}")
set(CONFIG_FILE "${etc_dir}/stagecap/stagecapd.yaml")
# One staging folder per destination: installs into different prefixes (a
# test's and CPack's) may run at the same time.
string(MD5 destination "$ENV{DESTDIR}|${prefix}")
set(out "${STAGECAP_STAGING_DIR}/${destination}")
configure_file("${STAGECAP_SOURCE_DIR}/deploy/stagecapd.service.in" "${out}/stagecapd.service" @ONLY)
configure_file("${STAGECAP_SOURCE_DIR}/deploy/stagecapd.yaml.in" "${out}/stagecapd.yaml" @ONLY)
# Debian's changelog and copyright (lintian: every package has both).
string(TIMESTAMP date "%a, %d %b %Y %H:%M:%S +0000" UTC)
# The package has a Debian revision (0.1.0-1): the changelog is changelog.Debian.
configure_file("${STAGECAP_SOURCE_DIR}/deploy/debian/changelog.in" "${out}/changelog.Debian" @ONLY)
file(REMOVE "${out}/changelog.Debian.gz")
execute_process(COMMAND gzip -9n "${out}/changelog.Debian" RESULT_VARIABLE gz)
if(NOT gz EQUAL 0)
  message(FATAL_ERROR "gzip ${out}/changelog.Debian failed")
endif()
# Manual pages, compressed as Debian ships them.
foreach(page stagecap.1 stagecapd.8)
  file(COPY "${STAGECAP_SOURCE_DIR}/deploy/man/${page}" DESTINATION "${out}")
  file(REMOVE "${out}/${page}.gz")
  execute_process(COMMAND gzip -9n "${out}/${page}" RESULT_VARIABLE gz)
  if(NOT gz EQUAL 0)
    message(FATAL_ERROR "gzip ${out}/${page} failed")
  endif()
endforeach()
file(INSTALL "${out}/stagecap.1.gz" DESTINATION "${MANDIR_FULL}/man1")
file(INSTALL "${out}/stagecapd.8.gz" DESTINATION "${MANDIR_FULL}/man8")
file(INSTALL "${out}/stagecapd.service" DESTINATION "${unit_dir}")
# The config is the administrator's once installed: an install over an
# edited one leaves it and puts the new example beside it (dpkg does the
# same for the package's conffile).
set(config "$ENV{DESTDIR}${etc_dir}/stagecap/stagecapd.yaml")
if(EXISTS "${config}")
  file(READ "${config}" installed_text)
  file(READ "${out}/stagecapd.yaml" new_text)
endif()
if(EXISTS "${config}" AND NOT installed_text STREQUAL new_text)
  file(RENAME "${out}/stagecapd.yaml" "${out}/stagecapd.yaml.new")
  file(INSTALL "${out}/stagecapd.yaml.new" DESTINATION "${etc_dir}/stagecap")
  message(STATUS "Kept the edited ${etc_dir}/stagecap/stagecapd.yaml; the new example is stagecapd.yaml.new")
else()
  file(INSTALL "${out}/stagecapd.yaml" DESTINATION "${etc_dir}/stagecap")
endif()
file(INSTALL "${out}/changelog.Debian.gz" "${STAGECAP_SOURCE_DIR}/deploy/debian/copyright"
  DESTINATION "${DOC_DIR}")
file(REMOVE_RECURSE "${out}")  # one staging folder per install, gone afterwards
