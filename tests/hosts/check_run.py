#!/usr/bin/env python3
"""Checks one run of tests/hosts/hosts.yaml (one run folder per host): every launcher ended ok,
every learner's counts reconcile with the producer and the augmenters (0 lost, 0 duplicated,
digests match), and, given a reference run, the synthetic data and the learners' training are
bit-identical to it. Prints the figures; exit 1 naming every failed check.
Usage: check_run.py RUN_DIR [REFERENCE_RUN_DIR]   (RUN_DIR/h1, h2, h3 are the hosts' run folders)"""
import filecmp
import json
import os
import sys

run = sys.argv[1]
ref = sys.argv[2] if len(sys.argv) > 2 else None
problems = []


def check(ok, what):
    if not ok:
        problems.append(what)
    return ok


def summary(host):
    path = os.path.join(run, host, "summary.json")
    try:
        with open(path) as f:
            return json.load(f)
    except Exception as e:
        problems.append(f"{path}: {e}")
        return {"stages": []}


hosts = {h: summary(h) for h in ("h1", "h2", "h3")}
results = {}
for h, s in hosts.items():
    check(s.get("result") == "ok", f"{h}: launcher result {s.get('result')!r} ({s.get('message', '')[:200]})")
    for st in s["stages"]:
        # Every launcher saw every stage end with exit code 0, its own and the others'.
        check(st.get("exit_code") == 0, f"{h}: stage {st['name']} seen as {st.get('state')!r}")
        if not st.get("remote"):
            check(st.get("host") == h, f"{h}: ran {st['name']}, placed on {st.get('host')}")
            results[st["name"]] = (h, st.get("result") or {})


def result(name, key):
    r = results.get(name, ("?", {}))[1]
    return r.get(key) if isinstance(r, dict) else None


real = result("produce", "transitions")
check(real == 2000, f"produce published {real} transitions, not the dataset's 2000")
check(result("produce", "complete_readers") == 4, f"produce: {result('produce', 'complete_readers')} complete readers, not 4")
synthetic = 0
for shard in ("augment/shard0", "augment/shard1"):
    check(result(shard, "real_received") == real, f"{shard} received {result(shard, 'real_received')} real, not {real}")
    pub = result(shard, "synthetic_published") or 0
    check(pub > 0 and pub == result(shard, "accepted"), f"{shard}: published {pub}, accepted {result(shard, 'accepted')}")
    check(result(shard, "complete_readers") == 2, f"{shard}: {result(shard, 'complete_readers')} complete readers, not 2")
    synthetic += pub
check((result("augment/shard0", "shard_transitions") or 0) + (result("augment/shard1", "shard_transitions") or 0) == real,
      "the shards do not cover the real stream")

figures = []
for learner in ("learn/a", "learn/b"):
    host = results.get(learner, ("?",))[0]
    check(result(learner, "real_received") == real, f"{learner}: real {result(learner, 'real_received')} != {real}")
    check(result(learner, "synthetic_received") == synthetic,
          f"{learner}: synthetic {result(learner, 'synthetic_received')} != {synthetic} published")
    check(result(learner, "complete") is True, f"{learner}: not complete")
    check(result(learner, "canonical_order") is True, f"{learner}: not trained in canonical order")
    retrans = dups = replays = 0
    for stream in result(learner, "streams") or []:
        name = stream.get("stream")
        check(stream.get("complete") is True, f"{learner}: stream {name} incomplete")
        check(stream.get("transitions_rejected") == 0 and stream.get("batches_rejected") == 0,
              f"{learner}: stream {name} rejected {stream.get('transitions_rejected')} transitions")
        want = real if name == "real" else synthetic
        check(stream.get("transitions_accepted") == want,
              f"{learner}: stream {name} accepted {stream.get('transitions_accepted')}, published {want} (lost or duplicated)")
        for w in stream.get("writers", []):
            check(w.get("digest_ok") is True, f"{learner}: {name} writer {w.get('writer_name')}: digest sum differs")
            check(not w.get("missing") and not w.get("unrecoverable"),
                  f"{learner}: {name} writer {w.get('writer_name')}: missing {w.get('missing')} unrecoverable {w.get('unrecoverable')}")
            check(w.get("transitions_accepted") == w.get("expected_transitions"),
                  f"{learner}: {name} writer {w.get('writer_name')}: {w.get('transitions_accepted')} of {w.get('expected_transitions')}")
            retrans += w.get("retransmissions", 0)
            dups += w.get("duplicates", 0)
            replays += w.get("replay_requests", 0)
    figures.append(f"{learner}@{host}: real {result(learner, 'real_received')}, synthetic {result(learner, 'synthetic_received')}, "
                   f"duplicates dropped {dups}, batches replayed {retrans}, replay requests {replays}")

if ref:
    for shard, host in (("0", "h1"), ("1", "h2")):
        a = os.path.join(ref, host, f"synthetic-shard{shard}.hdf5")
        b = os.path.join(run, host, f"synthetic-shard{shard}.hdf5")
        check(os.path.exists(b) and filecmp.cmp(a, b, shallow=False), f"synthetic shard {shard}: {b} differs from {a}")
    for learner, host in (("a", "h2"), ("b", "h3")):
        for f in ("metrics.jsonl", "evaluations.csv"):
            a = os.path.join(ref, host, "learn", learner, f)
            b = os.path.join(run, host, "learn", learner, f)
            check(os.path.exists(b) and os.path.getsize(b) > 0 and filecmp.cmp(a, b, shallow=False),
                  f"learn/{learner}: {b} differs from the reference")

print(f"  real {real}, synthetic {synthetic}; " + "; ".join(figures))
if ref:
    print("  synthetic files and learners' metrics " + ("identical to the reference run" if not problems else "checked"))
for p in problems:
    print("  FAILED: " + p)
sys.exit(1 if problems else 0)
