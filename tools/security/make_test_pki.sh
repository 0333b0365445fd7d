#!/usr/bin/env bash
# A throw-away test PKI for the rig's DDS Security profile (docs/security.md):
# openssl only, EC P-256 keys, a few seconds. Never for flight or a shared
# network: the CA keys sit next to the certificates, unencrypted.
#
#   bash tools/security/make_test_pki.sh OUT_DIR
#
# Layout (what calib-task / calib-sim / calib-ground monitor --security OUT_DIR read):
#   OUT_DIR/identity_ca.pem        the identity CA's certificate (trust anchor of authentication)
#   OUT_DIR/permissions_ca.pem     the permissions CA's certificate (signs governance and permissions)
#   OUT_DIR/governance.p7s         signed governance (governance.xml is the text that was signed)
#   OUT_DIR/ROLE/cert.pem          ROLE's identity certificate, signed by the identity CA
#   OUT_DIR/ROLE/key.pem           its private key
#   OUT_DIR/ROLE/permissions.p7s   its signed permissions (permissions.xml: the text)
#     for ROLE in sim task operator monitor
#   OUT_DIR/ca/                    the CAs' keys and openssl's CA database (not read by the rig)
# and, for the attack tests, complete trees that differ from OUT_DIR in one file of role `task`:
#   OUT_DIR/attack/other_ca/       task/cert.pem signed by another CA (same subject)
#   OUT_DIR/attack/expired/        task/cert.pem signed by the identity CA, valid 2020-01-01..2020-01-02 only
#   OUT_DIR/attack/tampered/       task/permissions.p7s signed, then edited (task may publish calib_config)
set -euo pipefail

if [ $# -ne 1 ]; then
  echo "usage: $0 OUT_DIR" >&2
  exit 2
fi
command -v openssl >/dev/null || { echo "make_test_pki: openssl not found (apt-get install openssl)" >&2; exit 1; }
OUT=$1
rm -rf "$OUT"
mkdir -p "$OUT/ca"
OUT=$(cd "$OUT" && pwd)
CA=$OUT/ca
ORG="/C=NL/O=calib SIL test PKI"
# The domain ids the rig may use: calib-* --domain takes 0..230.
DOMAIN_MIN=0
DOMAIN_MAX=230

# Dates in the permissions documents (UTC, the DDS Security format).
NOT_BEFORE=2020-01-01T00:00:00
NOT_AFTER=2099-12-31T23:59:59

newkey() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

# A self-signed CA: $1 file stem, $2 common name, $3 key usage. The
# permissions CA signs the S/MIME documents itself, so it needs digitalSignature.
make_ca() {
  newkey "$CA/$1_key.pem"
  openssl req -x509 -new -key "$CA/$1_key.pem" -sha256 -days 3650 -subj "$ORG/CN=$2" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,$3" -out "$CA/$1.pem"
}

# An `openssl ca` set-up for a CA (needed for -startdate/-enddate).
ca_config() {
  local stem=$1 dir=$CA/$1.db
  mkdir -p "$dir"
  : >"$dir/index.txt"
  echo 1000 >"$dir/serial"
  cat >"$dir/ca.cnf" <<CNF
[ ca ]
default_ca = this_ca
[ this_ca ]
dir = $dir
database = $dir/index.txt
new_certs_dir = $dir
serial = $dir/serial
certificate = $CA/$stem.pem
private_key = $CA/${stem}_key.pem
default_md = sha256
policy = any
unique_subject = no
copy_extensions = none
x509_extensions = leaf
[ any ]
countryName = optional
organizationName = optional
commonName = supplied
[ leaf ]
basicConstraints = critical,CA:FALSE
keyUsage = critical,digitalSignature,keyAgreement
CNF
}

# An identity: $1 CA stem, $2 out dir, $3 common name; optional $4 $5 start and end date (YYYYMMDDHHMMSSZ).
issue() {
  local stem=$1 dir=$2 cn=$3
  mkdir -p "$dir"
  newkey "$dir/key.pem"
  openssl req -new -key "$dir/key.pem" -subj "$ORG/CN=$cn" -out "$dir/req.csr"
  local dates=(-days 3650)
  if [ $# -ge 5 ]; then dates=(-startdate "$4" -enddate "$5"); fi
  openssl ca -batch -notext -config "$CA/$stem.db/ca.cnf" "${dates[@]}" -in "$dir/req.csr" -out "$dir/cert.pem" 2>/dev/null
  rm -f "$dir/req.csr"
}

# S/MIME signature by the permissions CA: $1 xml in, $2 p7s out.
sign() {
  openssl smime -sign -in "$1" -text -out "$2" -signer "$CA/permissions_ca.pem" -inkey "$CA/permissions_ca_key.pem"
}

topics() {  # <topic> lines
  local t
  for t in "$@"; do printf '            <topic>%s</topic>\n' "$t"; done
}

# Permissions of one role: $1 role dir, $2 "publish topics", $3 "subscribe topics".
permissions() {
  local dir=$1 pub=$2 sub=$3 subject
  subject=$(openssl x509 -in "$dir/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  {
    cat <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="calib_$(basename "$dir")">
      <subject_name>$subject</subject_name>
      <validity>
        <not_before>$NOT_BEFORE</not_before>
        <not_after>$NOT_AFTER</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range><min>$DOMAIN_MIN</min><max>$DOMAIN_MAX</max></id_range>
        </domains>
XML
    if [ -n "$pub" ]; then
      printf '        <publish>\n          <topics>\n'; topics $pub; printf '          </topics>\n        </publish>\n'
    fi
    if [ -n "$sub" ]; then
      printf '        <subscribe>\n          <topics>\n'; topics $sub; printf '          </topics>\n        </subscribe>\n'
    fi
    cat <<XML
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  } >"$dir/permissions.xml"
  sign "$dir/permissions.xml" "$dir/permissions.p7s"
}

# The topics of fsw/dds/topics.cpp, by who may write them.
SENSORS="calib_star_tracker calib_gps calib_centroid"
# What each role writes ("publish") and reads ("subscribe"): docs/security.md, Roles.
ROLE_PUB_sim="$SENSORS calib_sim_tick calib_truth calib_exposure_truth"
ROLE_SUB_sim="calib_tick_ack calib_health"
ROLE_PUB_task="calib_estimate calib_health calib_tick_ack"
ROLE_SUB_task="$SENSORS calib_sim_tick calib_config calib_catalogue"
ROLE_PUB_operator="calib_config calib_catalogue"
ROLE_SUB_operator=""
ROLE_PUB_monitor=""
ROLE_SUB_monitor="calib_estimate calib_health calib_tick_ack calib_truth calib_exposure_truth"

make_ca identity_ca "calib identity CA" keyCertSign,cRLSign
make_ca permissions_ca "calib permissions CA" keyCertSign,cRLSign,digitalSignature
make_ca other_ca "some other identity CA" keyCertSign,cRLSign
for stem in identity_ca other_ca; do ca_config "$stem"; done
cp "$CA/identity_ca.pem" "$CA/permissions_ca.pem" "$OUT/"

# Governance: one rule for every domain the rig may use and every calib_ topic.
cat >"$OUT/governance.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>$DOMAIN_MIN</min><max>$DOMAIN_MAX</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>SIGN</discovery_protection_kind>
      <liveliness_protection_kind>SIGN</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>calib_*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>SIGN</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
sign "$OUT/governance.xml" "$OUT/governance.p7s"

for role in sim task operator monitor; do
  issue identity_ca "$OUT/$role" "calib $role"
  pub=ROLE_PUB_$role sub=ROLE_SUB_$role
  permissions "$OUT/$role" "${!pub}" "${!sub}"
done

# Attack trees: copies of the good one, one file of `task` replaced.
for attack in other_ca expired tampered; do
  mkdir -p "$OUT/attack/$attack"
  cp "$OUT"/identity_ca.pem "$OUT"/permissions_ca.pem "$OUT"/governance.p7s "$OUT/attack/$attack/"
  for role in sim task operator monitor; do cp -r "$OUT/$role" "$OUT/attack/$attack/"; done
done
# Same subject as the real task, so only the signature chain is wrong.
issue other_ca "$OUT/attack/other_ca/task" "calib task"
issue identity_ca "$OUT/attack/expired/task" "calib task" 20200101000000Z 20200102000000Z
permissions "$OUT/attack/other_ca/task" "$ROLE_PUB_task" "$ROLE_SUB_task"
permissions "$OUT/attack/expired/task" "$ROLE_PUB_task" "$ROLE_SUB_task"
# Tampered: a grant edited after signing (the signature no longer matches).
sed -i 's|<topic>calib_estimate</topic>|<topic>calib_config</topic>|' "$OUT/attack/tampered/task/permissions.p7s"
grep -q '<topic>calib_config</topic>' "$OUT/attack/tampered/task/permissions.p7s" ||
  { echo "make_test_pki: tampering failed" >&2; exit 1; }

echo "make_test_pki: test PKI in $OUT (roles sim task operator monitor; attack trees in $OUT/attack)"
