#!/usr/bin/env bash
# Makes the DDS Security material of a TREP-R graph in DIR (default out/security): an identity CA
# and a permissions CA, one identity (key + certificate) and one signed permissions document per
# role, and the signed governance document. Idempotent: keys and certificates are made once (a
# certificate within 30 days of expiry is reissued); the documents are rewritten and re-signed
# every time, so they follow this file. Private keys are mode 0600 under DIR, never in the repo.
#   deploy/security/make_security.sh [DIR] [--protection sign|encrypt]
set -euo pipefail -f  # -f: the grants hold glob patterns (*), never file names
umask 077
dir=out/security
protection=sign
while (($#)); do
  case $1 in
    --protection) protection=${2:-}; shift 2 || { echo "make_security: --protection needs a value" >&2; exit 2; } ;;
    --protection=*) protection=${1#*=}; shift ;;
    -h|--help) sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "make_security: unknown option '$1'" >&2; exit 2 ;;
    *) dir=$1; shift ;;
  esac
done
case $protection in
  sign) kind=SIGN ;;
  encrypt) kind=ENCRYPT ;;
  *) echo "make_security: --protection: expected sign or encrypt, got '$protection'" >&2; exit 2 ;;
esac
command -v openssl >/dev/null || { echo "make_security: openssl is not installed (scripts/setup.sh installs it)" >&2; exit 2; }
mkdir -p "$dir/private"
dir=$(cd "$dir" && pwd)
# Launches that start together share one DIR: one writer at a time.
exec 9>"$dir/.lock"
flock 9

# role|publishes|subscribes|partitions (topics and partitions are fnmatch patterns; "-" for none).
# The topic catalog (components/include/trep/components/topics.hpp) says who writes and reads what;
# tests/deploy/test_security.cpp checks that these grants agree with it.
roles=(
  "trep_trajectory|trep/trajectory trep/lifecycle|trep/plant/state|trep.*"
  "trep_controller|trep/controller/command trep/controller/diagnostics trep/controller/base_estimate trep/lifecycle|trep/plant/state trep/trajectory|trep.*"
  "trep_plant_sim|trep/plant/state trep/lifecycle|trep/controller/command trep/trajectory|trep.*"
  "trep_hw_bridge|trep/plant/state trep/bridge/status trep/lifecycle|trep/controller/command trep/trajectory trep/bridge/estop|trep.*"
  "trep_logger|trep/lifecycle|*|trep.*"
  "trep_launch|trep/bridge/estop|trep/controller/diagnostics trep/trajectory trep/bridge/status trep/lifecycle|trep.*"
  "trep_live_view|trep/lifecycle|*|trep.*"
  "trep_scene|trep/viz/scene trep/lifecycle|trep/plant/state trep/trajectory|trep.*"
  "trep_topic|-|*|trep.*"
  "trep_operator|trep/bridge/estop|*|trep.*"
  "trep_log_play|*|-|trep.replay"
)

make_ca() {  # name, common name
  local key="$dir/private/$1.key" cert="$dir/$1.pem"
  if [ ! -s "$key" ] || [ ! -s "$cert" ] || ! openssl x509 -in "$cert" -noout -checkend $((30 * 86400)) >/dev/null; then
    openssl ecparam -name prime256v1 -genkey -noout -out "$key"
    openssl req -x509 -new -sha256 -key "$key" -subj "/O=TREP-R/CN=$2" -days 3650 -out "$cert"
    echo "make_security: made $1"
  fi
}
make_ca identity_ca "TREP-R identity CA"
make_ca permissions_ca "TREP-R permissions CA"

# Written aside and renamed: a process of another launch sharing DIR may be reading them now.
sign() {  # document in, signed out: S/MIME with the permissions CA, as DDS Security's access control expects
  openssl smime -sign -text -in "$1" -out "$2.tmp" -signer "$dir/permissions_ca.pem" -inkey "$dir/private/permissions_ca.key"
  mv -f "$2.tmp" "$2"
}

xml_list() {  # tag, space-separated patterns
  local p
  for p in $2; do printf '              <%s>%s</%s>\n' "$1" "$p" "$1"; done
}

rule() {  # publish|subscribe, topics, partitions
  [ "$2" = "-" ] && return 0
  printf '          <%s>\n            <topics>\n%s\n            </topics>\n            <partitions>\n%s\n            </partitions>\n          </%s>\n' \
    "$1" "$(xml_list topic "$2")" "$(xml_list partition "$3")" "$1"
}

not_before=$(date -u -d '-1 day' +%Y-%m-%dT%H:%M:%S)
not_after=$(date -u -d '+10 years' +%Y-%m-%dT%H:%M:%S)
for entry in "${roles[@]}"; do
  IFS='|' read -r role publishes subscribes partitions <<<"$entry"
  mkdir -p "$dir/$role"
  key="$dir/$role/key.pem" cert="$dir/$role/cert.pem"
  if [ ! -s "$key" ] || [ ! -s "$cert" ] || ! openssl x509 -in "$cert" -noout -checkend $((30 * 86400)) >/dev/null ||
     ! openssl verify -CAfile "$dir/identity_ca.pem" "$cert" >/dev/null 2>&1; then
    openssl ecparam -name prime256v1 -genkey -noout -out "$key"
    openssl req -new -sha256 -key "$key" -subj "/O=TREP-R/CN=$role" -out "$dir/$role/cert.csr"
    openssl x509 -req -sha256 -in "$dir/$role/cert.csr" -CA "$dir/identity_ca.pem" -CAkey "$dir/private/identity_ca.key" \
      -CAcreateserial -CAserial "$dir/private/identity_ca.srl" -days 365 -out "$cert" 2>/dev/null
    rm -f "$dir/$role/cert.csr"
    echo "make_security: made identity $role"
  fi
  subject=$(openssl x509 -in "$cert" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  cat >"$dir/$role/permissions.xml.tmp" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$role">
      <subject_name>$subject</subject_name>
      <validity>
        <not_before>$not_before</not_before>
        <not_after>$not_after</not_after>
      </validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>232</max></id_range></domains>
$(rule publish "$publishes" "$partitions")
$(rule subscribe "$subscribes" "$partitions")
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  mv -f "$dir/$role/permissions.xml.tmp" "$dir/$role/permissions.xml"
  sign "$dir/$role/permissions.xml" "$dir/$role/permissions.p7s"
done

# Command and state move the robot: signed or encrypted (--protection); every topic's readers and
# writers need a grant; no unauthenticated participant joins. Endpoint discovery and liveliness go
# over the secure built-in endpoints (enable_*_protection), signed (the domain's *_protection_kind).
# They need each secure participant to take its discovery on one thread (trep::dds::use_discovery_from_env):
# Fast DDS 2.9.1's handshakes race otherwise, and a pair never matched in about one start in five.
# The protection is the submessage's (metadata_protection_kind), which covers the serialized data
# inside it: payload protection (data_protection_kind) in Fast DDS 2.9.1 here leaves every reader
# without the writer's key material ("Error decoding encoded payload"), and no sample arrives.
topic_rule() {  # expression, submessage protection
  cat <<XML
        <topic_rule>
          <topic_expression>$1</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>$2</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
XML
}
cat >"$dir/governance.xml.tmp" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>232</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>SIGN</discovery_protection_kind>
      <liveliness_protection_kind>SIGN</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
$(topic_rule trep/controller/command $kind)
$(topic_rule trep/plant/state $kind)
$(topic_rule '*' NONE)
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
mv -f "$dir/governance.xml.tmp" "$dir/governance.xml"
sign "$dir/governance.xml" "$dir/governance.p7s"
echo "$protection" >"$dir/protection"
set +f
chmod 0600 "$dir"/private/* "$dir"/*/key.pem
