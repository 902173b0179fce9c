#!/usr/bin/env bash
# Prove the README's two commands work from nothing: build a minimal Debian chroot with
# debootstrap, add only python3 (the set-up contract's starting point), clone this repository's
# committed HEAD into it, and run `./run demo` and `./run test` there, timing each.
#
#   tools/fresh-machine-check.sh [bookworm|trixie] [--keep]
#
# Needs root, debootstrap and network access to deb.debian.org and PyPI.  The host's CA
# certificates (/usr/local/share/ca-certificates, /etc/ssl/certs) and pip settings
# (/etc/pip.conf, /etc/xdg/pip, PIP_* variables) are carried in, because downloads on a
# machine behind a TLS-inspecting proxy fail their certificate checks without them.
# The log goes to /var/tmp/lipstim-fresh-SUITE.log; the last lines summarise the timings.
set -euo pipefail
suite=${1:-bookworm}
keep=${2:-}
repo=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
root=/var/tmp/lipstim-fresh-$suite
log=/var/tmp/lipstim-fresh-$suite.log
mirror=${DEBIAN_MIRROR:-http://deb.debian.org/debian}

[[ $(id -u) -eq 0 ]] || { echo "run as root (debootstrap and chroot need it)" >&2; exit 2; }
command -v debootstrap >/dev/null || { echo "install debootstrap first: apt-get install debootstrap" >&2; exit 2; }

cleanup() {
  for m in dev/pts dev proc sys; do umount -l "$root/$m" 2>/dev/null || true; done
  [[ $keep == --keep ]] || rm -rf "$root"
}
trap cleanup EXIT
cleanup
: >"$log"
stamp() { date +%s.%N; }
elapsed() { printf '%.1f' "$(echo "$2 - $1" | bc -l 2>/dev/null || python3 -c "print($2-$1)")"; }
note() { printf '[fresh-%s] %s\n' "$suite" "$*" | tee -a "$log"; }

t0=$(stamp)
note "debootstrap --variant=minbase $suite"
debootstrap --variant=minbase "$suite" "$root" "$mirror" >>"$log" 2>&1
t1=$(stamp)

mount -t proc proc "$root/proc"
mount --rbind /sys "$root/sys"
mount --rbind /dev "$root/dev"
cp /etc/resolv.conf "$root/etc/resolv.conf"
mkdir -p "$root/usr/local/share/ca-certificates" "$root/etc/ssl"
cp -a /usr/local/share/ca-certificates/. "$root/usr/local/share/ca-certificates/" 2>/dev/null || true
cp -aL /etc/ssl/certs "$root/etc/ssl/"
[[ -f /etc/pip.conf ]] && cp /etc/pip.conf "$root/etc/pip.conf"
[[ -d /etc/xdg/pip ]] && mkdir -p "$root/etc/xdg" && cp -a /etc/xdg/pip "$root/etc/xdg/"

in_root() {
  chroot "$root" /usr/bin/env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 TERM=dumb \
    $(env | grep -E '^(PIP_[A-Z_]+|SSL_CERT_FILE|SSL_CERT_DIR|REQUESTS_CA_BUNDLE|CURL_CA_BUNDLE)=' | tr '\n' ' ') \
    bash -c "$1"
}

note "apt-get install python3 (the contract's starting point: Debian + Python 3.11+)"
in_root "apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends python3" >>"$log" 2>&1
note "python: $(in_root 'python3 -V')"
git clone -q "$repo" "$root/root/lipstim"
note "cloned $(git -C "$repo" rev-parse --short HEAD) into the chroot"

t2=$(stamp)
note "./run demo (first run: installs Debian packages and .venv, then renders)"
in_root "cd /root/lipstim && ./run demo" 2>&1 | tee -a "$log"
t3=$(stamp)
note "./run setup again (idempotent: must take seconds)"
in_root "cd /root/lipstim && ./run setup && ./run lipstim --version" 2>&1 | tee -a "$log"
t4=$(stamp)
note "./run test"
set +e
in_root "cd /root/lipstim && ./run test -q" 2>&1 | tee -a "$log"
rc=${PIPESTATUS[0]}
set -e
t5=$(stamp)
note "probe of demo-out/aba.mp4: $(in_root "cd /root/lipstim && .venv/bin/python -c \"import av; s=av.open('demo-out/aba.mp4').streams.video[0]; print(s.codec_context.name, s.codec_context.pix_fmt, s.base_rate, s.average_rate, s.frames, 'frames')\"")"
note "summary: debootstrap $(elapsed "$t0" "$t1") s; first ./run demo $(elapsed "$t2" "$t3") s; second ./run setup $(elapsed "$t3" "$t4") s; ./run test $(elapsed "$t4" "$t5") s (exit $rc)"
exit "$rc"
