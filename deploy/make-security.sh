#!/usr/bin/env bash
# Makes what a DDS Security deployment of hipode needs (OMG DDS Security 1.1, builtin plugins),
# with openssl:
#   DIR/ca.pem, DIR/ca.key           the CA that signs identities, governance and permissions
#   DIR/governance.xml, .p7s         every domain 0..230 (Cyclone reads no higher id): authenticated
#                                    participants only, encrypted discovery, liveliness and data,
#                                    access control on
#   DIR/identities/NAME/cert.pem     one identity per stage (CN=NAME), its key.pem,
#   DIR/identities/NAME/permissions.xml, .p7s   what its role may publish and subscribe
# An existing CA is kept, so identities can be added later; an existing identity is remade.
# Executables use it with --security DIR --identity NAME (or HIPODE_SECURITY, HIPODE_SECURITY_IDENTITY);
# a pipeline with a `security:` section gets it from hipode-launch. docs/security.md explains it.
set -euo pipefail

usage() {
  cat <<'EOF'
usage: deploy/make-security.sh DIR [options] NAME=ROLE...

  NAME    identity name (a stage name; '/' becomes '.'), also its certificate's CN
  ROLE    producer   writes hipode/REAL/{transitions,end,description,heartbeat}, reads their feedback
          augmenter  reads REAL streams, writes SYNTHETIC streams (and the feedback of what it reads)
          consumer   reads REAL and SYNTHETIC streams, writes their feedback and hipode/learner_report
          launcher   reads hipode/status and hipode/learner_report; with hosts, writes and
                     reads hipode/launch/states and hipode/launch/liveness
          (every role but launcher also writes hipode/status)
options:
  --real PATTERN        stream names producers write (default: real*)
  --synthetic PATTERN   stream names augmenters write (default: synthetic*)
  --days N              validity of the identities' certificates and permissions (default 3650)
  --expired             issue the named identities with a certificate that expired in 2021 (for tests)
  --not-permitted-for T leave topic T, as the grants write it (e.g. 'hipode/real*/end'), out of the
                        named identities' grants (repeatable; for tests)
  -h, --help            this text
example:
  deploy/make-security.sh runs/security produce=producer augment.shard0=augmenter learn.td3bc=consumer launch=launcher
EOF
}

dir=""
real="real*"
synthetic="synthetic*"
days=3650
expired=0
denied=()
identities=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --real) real="$2"; shift 2 ;;
    --synthetic) synthetic="$2"; shift 2 ;;
    --days) days="$2"; shift 2 ;;
    --expired) expired=1; shift ;;
    --not-permitted-for) denied+=("$2"); shift 2 ;;
    -*) echo "make-security.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) if [[ -z "$dir" ]]; then dir="$1"; else identities+=("$1"); fi; shift ;;
  esac
done
if [[ -z "$dir" ]]; then usage >&2; exit 2; fi
command -v openssl >/dev/null || { echo "make-security.sh: openssl not found (apt-get install openssl)" >&2; exit 2; }
[[ "$days" =~ ^[0-9]+$ && "$days" -gt 0 ]] || { echo "make-security.sh: --days '$days' is not a positive number" >&2; exit 2; }

mkdir -p "$dir/identities"
dir="$(cd "$dir" && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# An `openssl ca` setup, so certificates can carry explicit dates (--expired).
cat > "$work/ca.cnf" <<EOF
[ca]
default_ca = hipode_ca
[hipode_ca]
database = $work/index.txt
new_certs_dir = $work
serial = $work/serial
default_md = sha256
policy = any
unique_subject = no
copy_extensions = none
[any]
countryName = optional
organizationName = optional
commonName = supplied
EOF
: > "$work/index.txt"
openssl rand -hex 16 > "$work/serial"

if [[ ! -f "$dir/ca.pem" || ! -f "$dir/ca.key" ]]; then
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$dir/ca.key" 2>/dev/null
  openssl req -x509 -new -key "$dir/ca.key" -sha256 -days 7300 -subj "/C=US/O=hipode/CN=hipode CA" \
    -out "$dir/ca.pem"
  chmod 600 "$dir/ca.key"
  echo "made CA $dir/ca.pem"
fi

sign() {  # sign FILE.xml -> FILE.p7s (S/MIME, as both vendors' access control plugins read it)
  openssl smime -sign -in "$1" -text -out "${1%.xml}.p7s" -signer "$dir/ca.pem" -inkey "$dir/ca.key"
}

cat > "$dir/governance.xml" <<'EOF'
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign "$dir/governance.xml"

# Topics of a stream (common/bus/stream.hpp): data the writer publishes, feedback its readers publish.
stream_data() { local t; for t in transitions end description heartbeat; do printf 'hipode/%s/%s ' "$1" "$t"; done; }
stream_feedback() { printf 'hipode/%s/feedback ' "$1"; }

topics_xml() {  # topics_xml TOPIC... -> <topic> lines, without the denied ones
  local topic d
  for topic in "$@"; do
    for d in "${denied[@]+"${denied[@]}"}"; do [[ "$topic" == "$d" ]] && continue 2; done
    echo "            <topic>$topic</topic>"
  done
}

rule() {  # rule "PUBLISHED..." "SUBSCRIBED..." -> an allow_rule
  local -a pub sub
  read -r -a pub <<< "$1"
  read -r -a sub <<< "$2"
  echo "      <allow_rule>"
  echo "        <domains><id_range><min>0</min><max>230</max></id_range></domains>"
  if [[ ${#pub[@]} -gt 0 ]]; then
    echo "        <publish><topics>"; topics_xml "${pub[@]}"; echo "        </topics></publish>"
  fi
  if [[ ${#sub[@]} -gt 0 ]]; then
    echo "        <subscribe><topics>"; topics_xml "${sub[@]}"; echo "        </topics></subscribe>"
  fi
  echo "      </allow_rule>"
}

role_rule() {
  case "$1" in
    producer)  rule "$(stream_data "$real") hipode/status" "$(stream_feedback "$real")" ;;
    augmenter) rule "$(stream_feedback "$real") $(stream_data "$synthetic") hipode/status" \
                    "$(stream_data "$real") $(stream_feedback "$synthetic")" ;;
    consumer)  rule "$(stream_feedback "$real") $(stream_feedback "$synthetic") hipode/status hipode/learner_report" \
                    "$(stream_data "$real") $(stream_data "$synthetic")" ;;
    launcher)  rule "hipode/launch/states hipode/launch/liveness" \
                    "hipode/status hipode/learner_report hipode/launch/states hipode/launch/liveness" ;;
    *) return 1 ;;
  esac
}

for entry in "${identities[@]+"${identities[@]}"}"; do
  name="${entry%%=*}"
  role="${entry#*=}"
  name="${name//\//.}"
  if [[ "$entry" != *=* || -z "$name" || ! "$name" =~ ^[A-Za-z0-9._-]+$ ]]; then
    echo "make-security.sh: '$entry' is not NAME=ROLE with NAME of letters, digits, '.', '_', '-'" >&2; exit 2
  fi
  grants="$(role_rule "$role")" || {
    echo "make-security.sh: '$entry': unknown role '$role' (producer, augmenter, consumer or launcher)" >&2; exit 2; }
  out="$dir/identities/$name"
  mkdir -p "$out"
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$out/key.pem" 2>/dev/null
  chmod 600 "$out/key.pem"
  openssl req -new -key "$out/key.pem" -subj "/C=US/O=hipode/CN=$name" -out "$work/$name.csr"
  if [[ $expired -eq 1 ]]; then
    dates=(-startdate 20200101000000Z -enddate 20210101000000Z)
    not_before="2020-01-01T00:00:00"; not_after="2021-01-01T00:00:00"
  else
    dates=(-days "$days")
    not_before="$(date -u -d '-1 day' +%Y-%m-%dT%H:%M:%S)"
    not_after="$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)"
  fi
  openssl ca -batch -config "$work/ca.cnf" -cert "$dir/ca.pem" -keyfile "$dir/ca.key" -notext \
    "${dates[@]}" -in "$work/$name.csr" -out "$out/cert.pem" 2>/dev/null
  # The subject twice: Fast DDS matches it written CN-first, Cyclone DDS C-first (docs/security.md).
  {
    echo '<?xml version="1.0" encoding="UTF-8"?>'
    echo '<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"'
    echo '     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">'
    echo "  <permissions>"
    for subject in "CN=$name,O=hipode,C=US" "C=US,O=hipode,CN=$name"; do
      echo "    <grant name=\"$name ($subject)\">"
      echo "      <subject_name>$subject</subject_name>"
      echo "      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>"
      echo "$grants"
      echo "      <default>DENY</default>"
      echo "    </grant>"
    done
    echo "  </permissions>"
    echo "</dds>"
  } > "$out/permissions.xml"
  sign "$out/permissions.xml"
  echo "made identity $name ($role) in $out"
done
