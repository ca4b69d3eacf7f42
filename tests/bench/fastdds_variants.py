#!/usr/bin/env python3
"""Fast DDS settings measured one at a time: each variant is a copy of deploy/qos whose fastdds.xml
differs from hipode's in one setting (or a named combination), run through hipode-bench-bus for
Fast DDS -> Fast DDS (and any other --pairs) beside ddsperf in the same run. Prints a markdown table
(the one in docs/bus.md, "Fast DDS settings") and, with --json, the bench's figures per variant.

  /usr/bin/python3 tests/bench/fastdds_variants.py --bench build/bin/hipode-bench-bus
  ... --variants udp,shm-32m --batch 256,1024 --repeats 3

Variants (udp is hipode's fastdds.xml as shipped):
  udp                 UDPv4 on loopback only (shipped)
  shm-<N>m            Fast DDS's shared-memory transport first, segments of N MB (UDP kept for
                      Cyclone peers), e.g. shm-1m, shm-16m, shm-32m
  dynamic             stream_data history memory DYNAMIC_REUSABLE instead of PREALLOCATED_WITH_REALLOC
  async               stream_data writers publish ASYNCHRONOUS (a sender thread) instead of in write()
  hb-<N>ms            stream_data writers' heartbeat period N ms (shipped: 10)
  a+b                 several of the above together, e.g. shm-32m+dynamic
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

NS = "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"
ET.register_namespace("", NS)


def q(tag):
    return f"{{{NS}}}{tag}"


def find_profile(root, kind, name):
    for element in root.iter(q(kind)):
        if element.get("profile_name") == name:
            return element
    raise SystemExit(f"fastdds.xml has no <{kind} profile_name=\"{name}\">")


def child(parent, tag):
    """The first child <tag> of parent, made if missing."""
    found = parent.find(q(tag))
    if found is None:
        found = ET.SubElement(parent, q(tag))
    return found


def apply_shm(root, megabytes):
    descriptors = root.find(f"{q('profiles')}/{q('transport_descriptors')}")
    shm = ET.SubElement(descriptors, q("transport_descriptor"))
    ET.SubElement(shm, q("transport_id")).text = "hipode_shm"
    ET.SubElement(shm, q("type")).text = "SHM"
    ET.SubElement(shm, q("segment_size")).text = str(megabytes * 1024 * 1024)
    ET.SubElement(shm, q("port_queue_capacity")).text = "1024"
    participant = find_profile(root, "participant", "hipode_loopback")
    transports = participant.find(f"{q('rtps')}/{q('userTransports')}")
    first = ET.Element(q("transport_id"))
    first.text = "hipode_shm"
    transports.insert(0, first)


def apply_stream_data(root, edit):
    for kind, name in (("data_writer", "stream_data_writer"), ("data_reader", "stream_data_reader")):
        edit(kind, find_profile(root, kind, name))


def apply_variant(root, part):
    shm = re.fullmatch(r"shm-(\d+)m", part)
    heartbeat = re.fullmatch(r"hb-(\d+)ms", part)
    if part == "udp":
        return
    if shm:
        apply_shm(root, int(shm.group(1)))
    elif part == "dynamic":
        apply_stream_data(root, lambda kind, p: setattr(child(p, "historyMemoryPolicy"), "text", "DYNAMIC_REUSABLE"))
    elif part == "async":
        def make_async(kind, profile):
            if kind == "data_writer":
                child(child(child(profile, "qos"), "publishMode"), "kind").text = "ASYNCHRONOUS"
        apply_stream_data(root, make_async)
    elif heartbeat:
        def set_heartbeat(kind, profile):
            if kind == "data_writer":
                period = child(child(profile, "times"), "heartbeatPeriod")
                child(period, "sec").text = "0"
                child(period, "nanosec").text = str(int(heartbeat.group(1)) * 1000000)
        apply_stream_data(root, set_heartbeat)
    else:
        raise SystemExit(f"unknown variant part '{part}' (see --help)")


def make_qos_dir(source, variant, into):
    folder = os.path.join(into, variant)
    shutil.copytree(source, folder)
    path = os.path.join(folder, "fastdds.xml")
    tree = ET.parse(path)
    for part in variant.split("+"):
        apply_variant(tree.getroot(), part)
    tree.write(path, xml_declaration=True, encoding="UTF-8")
    return folder


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument("--bench", default="build/bin/hipode-bench-bus")
    parser.add_argument("--qos", default=os.path.join(here, "..", "..", "deploy", "qos"), help="the shipped QoS folder")
    parser.add_argument("--variants", default="udp,shm-1m,shm-16m,shm-32m,dynamic,async,shm-32m+dynamic")
    parser.add_argument("--pairs", default="fastdds:fastdds")
    parser.add_argument("--batch", default="256,1024")
    parser.add_argument("--scale", default="1")
    parser.add_argument("--repeats", type=int, default=1, help="bench runs per variant (the median is shown)")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object instead")
    args = parser.parse_args()

    results = {}
    with tempfile.TemporaryDirectory(prefix="fastdds-variants-") as into:
        for variant in args.variants.split(","):
            folder = make_qos_dir(args.qos, variant, into)
            runs = []
            for repeat in range(args.repeats):
                command = [args.bench, "--qos-dir", folder, "--pairs", args.pairs, "--batch", *args.batch.split(","),
                           "--scale", args.scale, "--json"]
                print(f"{variant} ({repeat + 1}/{args.repeats}): {' '.join(command)}", file=sys.stderr, flush=True)
                done = subprocess.run(command, capture_output=True, text=True)
                if done.returncode != 0:
                    raise SystemExit(f"{variant}: hipode-bench-bus failed ({done.returncode}):\n{done.stderr}")
                runs.append(json.loads(done.stdout.strip().splitlines()[-1])["runs"])
            results[variant] = runs
    if args.json:
        print(json.dumps(results))
        return
    print("| variant | writer | reader | batch | MB/s (runs) | ddsperf MB/s | of ddsperf | Fast DDS's own MB/s | of Fast DDS's own | complete |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---|")

    def median(values):
        values = sorted(values)
        return values[len(values) // 2]

    for variant, runs in results.items():
        for i, first in enumerate(runs[0]):
            same = [r[i] for r in runs]
            rates = sorted(r["megabytes_per_s"] for r in same)
            rate, peer = median(rates), median(r["ddsperf_megabytes_per_s"] for r in same)
            shown = ", ".join(f"{x:.0f}" for x in rates)
            # hipode-bench-fastdds-peer on the same variant's fastdds.xml (Fast -> Fast rows only)
            own = median(r.get("fastdds_own_megabytes_per_s", 0) for r in same)
            own_cells = f"{own:.0f} | {100 * rate / own:.0f}%" if own else "- | -"
            print(f"| {variant} | {first['writer']} | {first['reader']} | {first['batch']} | {rate:.0f} ({shown}) | "
                  f"{peer:.0f} | {100 * rate / peer if peer else 0:.0f}% | {own_cells} | "
                  f"{'yes' if all(r['ok'] for r in same) else 'NO'} |")


if __name__ == "__main__":
    main()
