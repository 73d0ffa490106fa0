#!/usr/bin/env bash
# The Debian package's maintainer scripts, run as dpkg would in a mount
# namespace whose /etc, /var/lib and /run are overlays in a temporary folder
# (nothing on this machine changes), with logging stand-ins for systemctl and
# deb-systemd-invoke (no systemd runs here) and the real deb-systemd-helper
# and adduser:
#   fresh install -> the system user stagecap (video, plugdev), its home
#                    /var/lib/stagecap, the unit enabled, nothing started;
#   upgrade       -> same user, still enabled, a running daemon try-restarted;
#   upgrade after `disable` -> stays disabled (the administrator's choice);
#   remove        -> stopped, masked; purge -> unmasked and forgotten, the
#                    user and /var/lib/stagecap (the recordings) kept.
#
#   deb_maintainer_scripts.sh CONTROL_DIR UNIT_FILE WORK_DIR   (as root)
set -euo pipefail
control="$1"; unit="$2"; work="$3"
fail() { echo "FAIL: $*"; exit 1; }
[[ $(id -u) -eq 0 ]] || { echo "SKIPPED: the maintainer scripts need root (adduser)"; exit 0; }
unshare --mount true 2>/dev/null || { echo "SKIPPED: unshare --mount is not permitted here"; exit 0; }
getent passwd stagecap >/dev/null &&
  { echo "SKIPPED: this machine has a user stagecap (the package installed?): no fresh install"; exit 0; }
mkdir -p "$work/units" "$work/bin"
cp "$unit" "$work/units/"
# Logged; the offline `systemctl --root=/ preset` (deb-systemd-helper's
# enable on a first install: it writes links only) is passed on.
for tool in systemctl deb-systemd-invoke; do
  cat > "$work/bin/$tool" <<STANDIN
#!/bin/sh
echo "$tool \$*" >> "$work/calls.log"
case " \$* " in *" preset "*) exec /usr/bin/$tool "\$@" ;; esac
STANDIN
  chmod 755 "$work/bin/$tool"
done
cat > "$work/inside.sh" <<'INSIDE'
set -euo pipefail
control="$1"; work="$2"
fail() { echo "FAIL: $*"; exit 1; }
# Upper layers on a tmpfs of this namespace (an overlay upper dir cannot be
# on overlayfs, e.g. a container's /tmp); /var/log too (lastlog, faillog),
# and no syslog socket, so adduser's log lines go nowhere.
mkdir -p "$work/layers"
mount -t tmpfs stagecap_layers "$work/layers"
for d in etc var_lib var_log; do mkdir -p "$work/layers/$d.up" "$work/layers/$d.work"; done
ovl() { mount -t overlay overlay -o "lowerdir=$1,upperdir=$work/layers/$2.up,workdir=$work/layers/$2.work" "$1"; }
ovl /etc etc
ovl /var/lib var_lib
ovl /var/log var_log
if [[ -e /dev/log ]]; then mount --bind /dev/null /dev/log; fi
mount -t overlay overlay -o "lowerdir=$work/units:/usr/lib/systemd/system" /usr/lib/systemd/system
mount -t tmpfs stagecap_run /run
mkdir -p /run/systemd/system   # "systemd is running": the scripts talk to it
export PATH="$work/bin:$PATH" DPKG_MAINTSCRIPT_PACKAGE=stagecap
run() { DPKG_MAINTSCRIPT_NAME="$1" sh -e "$control/$1" "${@:2}" > "$work/$1.out" 2>&1 ||
          { cat "$work/$1.out"; fail "$*"; }; }
wants=/etc/systemd/system/multi-user.target.wants/stagecapd.service
getent passwd stagecap >/dev/null && fail "the user stagecap exists before the install"

: > "$work/calls.log"
run postinst configure
entry="$(getent passwd stagecap)" || fail "postinst created no user stagecap"
uid="$(echo "$entry" | cut -d: -f3)"
[[ $uid -lt 1000 ]] || fail "stagecap is not a system user (uid $uid)"
[[ "$(echo "$entry" | cut -d: -f6,7)" == "/var/lib/stagecap:/usr/sbin/nologin" ]] || fail "home/shell: $entry"
[[ "$(stat -c %U /var/lib/stagecap)" == stagecap ]] || fail "/var/lib/stagecap is not stagecap's"
groups=" $(id -nG stagecap) "
[[ "$groups" == *" video "* ]] || fail "stagecap is not in video: $groups"
if getent group plugdev >/dev/null; then [[ "$groups" == *" plugdev "* ]] || fail "not in plugdev"; fi
[[ "$(readlink "$wants")" == /lib/systemd/system/stagecapd.service ]] || fail "the unit is not enabled"
grep -Eq "start|restart" "$work/calls.log" && { cat "$work/calls.log"; fail "a fresh install started the daemon"; }
grep -q "systemctl --system daemon-reload" "$work/calls.log" || fail "no daemon-reload"
echo "install: user stagecap (uid $uid, groups$(id -nG stagecap | sed 's/^[^ ]*//')), unit enabled, not started"

: > "$work/calls.log"
run postinst configure 0.1.0-1
[[ "$(getent passwd stagecap | cut -d: -f3)" == "$uid" ]] || fail "the upgrade changed the user"
[[ -L "$wants" ]] || fail "the upgrade disabled the unit"
grep -q "deb-systemd-invoke try-restart stagecapd.service" "$work/calls.log" || fail "no try-restart"
deb-systemd-helper disable stagecapd.service >/dev/null
run postinst configure 0.1.0-1
[[ ! -e "$wants" ]] || fail "an upgrade re-enabled a unit the administrator disabled"
deb-systemd-helper enable stagecapd.service >/dev/null
echo "upgrade: same user, enabled stays enabled, disabled stays disabled, running daemon try-restarted"

: > "$work/calls.log"
run prerm remove
run postrm remove
grep -q "deb-systemd-invoke stop stagecapd.service" "$work/calls.log" || fail "remove did not stop it"
[[ "$(readlink /etc/systemd/system/stagecapd.service)" == /dev/null ]] || fail "remove did not mask it"
run postrm purge
[[ ! -e /etc/systemd/system/stagecapd.service && ! -L /etc/systemd/system/stagecapd.service ]] ||
  fail "purge left the mask"
[[ ! -e "$wants" ]] || fail "purge left the unit enabled"
getent passwd stagecap >/dev/null && [[ -d /var/lib/stagecap ]] || fail "purge removed the user or the recordings"
echo "remove: stopped and masked; purge: unmasked, not enabled, user and /var/lib/stagecap kept"
INSIDE
unshare --mount --propagation private bash "$work/inside.sh" "$control" "$work"
! getent passwd stagecap >/dev/null || fail "this machine has a user stagecap after the test"
echo "maintainer scripts: PASSED"
