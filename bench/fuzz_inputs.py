"""Fuzz every input a user hands the rig, at scale: config files, ``--set`` values, CLI arguments,
node parameters and corrupted bags.

Run: ``python bench/fuzz_inputs.py [--n 10000] [--seed 0] [--only configs,set,cli,params,bags]``
(tools/env.sh python ...). Minutes of run time, so it is a bench script, outside the test run; the
counts it prints are recorded in BENCHMARKS.md.

What passes (the README's promise for bad input):

- **no traceback**: an input is either accepted or refused with a
  :class:`~hdd_spindle_sim.errors.SpindleSimError` (ConfigError, BagError, OutputError, ...) whose
  text is one line; any other exception escaping the package's entry point is a failure;
- the CLI exits 0 or 2, and on 2 prints exactly one line ``hdd-spindle-rig: error: ...``
  (argparse's own usage refusals of unknown options also exit 2, and are counted apart);
- **nothing written on a refusal**: the sandbox directory the case may write into is unchanged.

Inputs are generated from a seeded ``numpy`` generator (reproducible): mutated copies of the
paper's configs (values of every type, unknown keys, non-mapping sections, huge integers, NaN,
broken YAML, binary bytes, empty files), ``SECTION.KEY=VALUE`` strings, argument lists for the
cheap commands, values of every declared parameter of the simulator and sweep nodes
(live ``set_parameters`` and start-up ``--ros-args -p``), and bags with truncations, flipped bytes,
overwritten, inserted and deleted spans, bad record lengths and broken ``metadata.yaml`` (every bag
is summarized, 1 in 4 fully decoded, 1 in 50 analyzed into an output directory).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import shutil
import sys
import tempfile
import time
import traceback
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "tests"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from hdd_spindle_sim.config import config_to_dict, load_config  # noqa: E402
from hdd_spindle_sim.errors import SpindleSimError  # noqa: E402

EX1 = ROOT / "config" / "paper_example1.yaml"
EX2 = ROOT / "config" / "paper_example2.yaml"


class Tally:
    """Counts of one input kind: accepted, refused (one line), failures with their first examples."""

    def __init__(self, kind: str) -> None:
        self.kind, self.counts, self.examples, self.t0 = kind, Counter(), [], time.perf_counter()

    def fail(self, what: str, case: object, detail: str) -> None:
        self.counts[what] += 1
        if len(self.examples) < 5:
            self.examples.append(f"{what}: {case!r:.200} -> {detail[-400:]}")

    def refused(self, err: BaseException, case: object) -> None:
        text = str(err)
        if "\n" in text or not text.strip():
            self.fail("multi-line or empty refusal", case, text)
        else:
            self.counts["refused"] += 1

    def report(self) -> int:
        n = sum(self.counts.values())
        bad = sum(v for k, v in self.counts.items() if k not in ("accepted", "refused", "argparse usage"))
        parts = ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        print(f"{self.kind:<8} {n:6d} cases in {time.perf_counter() - self.t0:7.1f} s: {parts}; failures {bad}")
        for line in self.examples:
            print(f"    {line}")
        return bad


def _tree(path: Path) -> list[tuple[str, int]]:
    return sorted((str(p.relative_to(path)), p.stat().st_size if p.is_file() else -1) for p in path.rglob("*"))


# -- generated values ------------------------------------------------------------------------------
_WORDS = ["", " ", "0", "1e3", "-1", "nan", ".inf", "true", "null", "~", "[", "{a: 1}", "- x", "H1", "upper",
          "outer_forward", "é", "\x00", "a" * 300, "1" * 400, "0x1f", "1_000", "+.5", "2e-308", "1e309", ":", "#"]


def random_value(rng: np.random.Generator, depth: int = 0):
    """A value of any YAML type, biased towards the edges (huge, tiny, NaN, empty, nested)."""
    kind = rng.integers(0, 11 if depth < 2 else 8)
    if kind == 0:
        return int(rng.choice([0, 1, -1, 2, 3, 12, 13, 64, 65, 400, 401, 10**6, -(10**9)]))
    if kind == 1:
        return int(rng.choice([1, -1])) * 10 ** int(rng.integers(10, 400))
    if kind == 2:
        return float(rng.choice([0.0, -0.0, 1e-300, 5e-324, 1e300, math.inf, -math.inf, math.nan, 0.3, 89.999]))
    if kind == 3:
        return float(rng.normal() * 10.0 ** rng.integers(-12, 12))
    if kind == 4:
        return str(rng.choice(_WORDS))
    if kind == 5:
        return "".join(chr(int(c)) for c in rng.integers(1, 0x2FF, rng.integers(0, 12)))
    if kind == 6:
        return bool(rng.integers(0, 2))
    if kind == 7:
        return None
    if kind == 8:
        return [random_value(rng, depth + 1) for _ in range(rng.integers(0, 4))]
    if kind == 9:
        return {str(random_value(rng, depth + 1))[:20]: random_value(rng, depth + 1) for _ in range(rng.integers(0, 3))}
    return {"nested": random_value(rng, depth + 1)}


def random_config_text(rng: np.random.Generator, base: dict) -> str | bytes:
    """A config file: a mutated paper config (mostly), else broken YAML, binary, empty or a scalar."""
    roll = rng.random()
    if roll < 0.04:
        return rng.integers(0, 256, rng.integers(1, 400), dtype=np.uint8).tobytes()
    if roll < 0.06:
        return str(rng.choice(["", "\n", "# comment only\n", "---\n", "...\n"]))
    if roll < 0.10:
        text = yaml.safe_dump(base, sort_keys=False)
        cut = int(rng.integers(0, len(text)))
        return text[:cut] + str(rng.choice(["[", "{", ": :", "\t", "'", "&a *b", "!!python/object:os.system x"])) \
            + text[cut:]
    if roll < 0.13:
        return yaml.safe_dump(random_value(rng))
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    for _ in range(rng.integers(1, 5)):
        sections = [k for k, v in data.items() if isinstance(v, dict)]
        action = rng.integers(0, 8)
        if action <= 3 and sections:   # a field gets any value
            sec = data[str(rng.choice(sections))]
            if sec:
                sec[str(rng.choice(list(sec)))] = random_value(rng)
        elif action == 4 and sections:   # a field or section goes
            sec = str(rng.choice(sections))
            if data[sec] and rng.random() < 0.7:
                del data[sec][str(rng.choice(list(data[sec])))]
            else:
                del data[sec]
        elif action == 5:   # a section becomes any value
            data[str(rng.choice(list(data)))] = random_value(rng)
        elif action == 6 and sections:   # an unknown key
            data[str(rng.choice(sections))][str(random_value(rng))[:30]] = random_value(rng)
        else:   # an unknown section, or name/seed of any type
            data[str(rng.choice(["name", "seed", "extra", "disks", str(random_value(rng))[:10]]))] = random_value(rng)
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=bool(rng.integers(0, 2)))


def random_override(rng: np.random.Generator, base: dict) -> str:
    """A ``--set`` string: mostly SECTION.KEY=VALUE with a known key and any value."""
    sections = [k for k, v in base.items() if isinstance(v, dict)]
    sec = str(rng.choice(sections + ["name", "seed", "bogus", ""]))
    key = str(rng.choice(list(base[sec]) + ["bogus"])) if sec in sections else str(rng.choice(["", "x", "a.b"]))
    if rng.random() < 0.5:
        value = yaml.safe_dump(random_value(rng), default_flow_style=True, width=10**6).strip()
        value = value.removesuffix("\n...").strip()
    else:
        value = str(rng.choice(_WORDS))
    path = sec if sec in ("name", "seed") else f"{sec}.{key}"
    form = rng.integers(0, 10)
    if form == 0:
        return path   # no '='
    if form == 1:
        return f"{path}.{key}={value}"
    return f"{path}={value}"


# -- the five kinds --------------------------------------------------------------------------------
def fuzz_configs(rng, n: int, sandbox: Path) -> Tally:
    tally, base = Tally("configs"), config_to_dict(load_config(EX1))
    path = sandbox / "config.yaml"
    for _ in range(n):
        text = random_config_text(rng, base)
        (path.write_bytes if isinstance(text, bytes) else lambda t: path.write_text(t, encoding="utf-8"))(text)
        before = _tree(sandbox)
        try:
            load_config(path)
            tally.counts["accepted"] += 1
        except SpindleSimError as err:
            tally.refused(err, text)
        except Exception as err:  # noqa: BLE001 - the point of the exercise
            tally.fail(f"traceback {type(err).__name__}", text, traceback.format_exc())
        if _tree(sandbox) != before:
            tally.fail("wrote on a refusal", text, str(_tree(sandbox)))
    return tally


def fuzz_overrides(rng, n: int, sandbox: Path) -> Tally:
    tally, base = Tally("--set"), config_to_dict(load_config(EX1))
    for _ in range(n):
        overrides = [random_override(rng, base) for _ in range(rng.integers(1, 4))]
        try:
            load_config(EX2 if rng.random() < 0.5 else EX1, overrides)
            tally.counts["accepted"] += 1
        except SpindleSimError as err:
            tally.refused(err, overrides)
        except Exception as err:  # noqa: BLE001
            tally.fail(f"traceback {type(err).__name__}", overrides, traceback.format_exc())
    return tally


def _cli_argv(rng, sandbox: Path, base: dict) -> list[str]:
    command = str(rng.choice(["bearing", "bearing", "bearing", "modes", "campbell", "frf", "analyze", "run"]))
    paths = [str(sandbox / "out" / "x.png"), str(sandbox / "file" / "x.png"), str(sandbox / "file"), "/proc/nope/x.png",
             str(sandbox), "", str(sandbox / "new" / "deep" / "dir"), "/dev/null/x", str(sandbox / "\x01")]
    config = str(rng.choice([str(EX1), str(EX2), str(sandbox / "config.yaml"), str(sandbox / "missing.yaml"),
                             str(sandbox / "file"), str(sandbox)]))
    rpm = str(rng.choice(["6400", "0", "-1", "nan", "1e400", "x", "", "5000.5", "1e6", "0:100:10", "0:1e300:1e-300",
                          "100:0:10", "0:100:0", "0:100", "1:2:3:4", " 7200 "]))
    argv = [command]
    if command == "analyze":
        argv += [str(rng.choice([str(sandbox / "bag"), str(sandbox / "file"), "/proc/nope"])),
                 "--out", str(rng.choice(paths))]
        if rng.random() < 0.3:
            argv += ["--topic", str(rng.choice(["force=/f", "x=/y", "ldv=", "ldv=/ldv", "=", "force"]))]
        return argv
    argv.append(config)
    for _ in range(rng.integers(0, 3)):
        argv += ["--set", random_override(rng, base)]
    if command == "run":
        return argv + ["--out", str(rng.choice(paths)), "--ros-domain-id",
                       str(rng.choice(["300", "-1", "x", "1.5", "", "233"]))]   # always refused before any node
    if command in ("bearing", "modes", "frf", "campbell"):
        argv += ["--rpm", rpm]
    if command in ("modes", "frf", "campbell") and rng.random() < 0.7:
        argv += ["--max-frequency-hz", str(rng.choice(["0", "-5", "nan", "inf", "1e400", "x", "10"]))]
    if command == "frf" and rng.random() < 0.5:
        argv += ["--n-freq", str(rng.choice(["0", "-1", "1e3", "100000001", "x", "3"]))]
    if command in ("bearing", "frf", "campbell") and rng.random() < 0.5:
        argv += ["--png", str(rng.choice(paths))]
    if rng.random() < 0.3:
        argv.append("--json")
    if rng.random() < 0.05:
        argv.append(str(rng.choice(["--bogus", "-x", "--rpm"])))
    return argv


def fuzz_cli(rng, n: int, sandbox: Path) -> Tally:
    from hdd_spindle_sim.cli import main

    tally, base = Tally("cli"), config_to_dict(load_config(EX1))
    (sandbox / "file").write_text("x")
    for _ in range(n):
        (sandbox / "config.yaml").write_text(str(random_config_text(rng, base)), encoding="utf-8", errors="replace")
        argv = _cli_argv(rng, sandbox, base)
        before = _tree(sandbox)
        out, err = io.StringIO(), io.StringIO()
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                status = main(argv)
        except SystemExit as exc:   # argparse: unknown option, missing argument
            status = "usage" if exc.code == 2 else exc.code
        except Exception as exc:  # noqa: BLE001
            tally.fail(f"traceback {type(exc).__name__}", argv, traceback.format_exc())
            continue
        lines = err.getvalue().strip().splitlines()
        if status == 0:
            tally.counts["accepted"] += 1
            for p in (sandbox / "out", sandbox / "new"):
                shutil.rmtree(p, ignore_errors=True)
            continue
        if status == "usage":
            tally.counts["argparse usage"] += 1
        elif status == 2 and len(lines) == 1 and lines[0].startswith("hdd-spindle-rig: error: "):
            tally.counts["refused"] += 1
        else:
            tally.fail(f"exit {status} with {len(lines)} stderr lines", argv, err.getvalue())
        if _tree(sandbox) != before:
            tally.fail("wrote on a refusal", argv, str(sorted(set(_tree(sandbox)) - set(before))))
            for p in (sandbox / "out", sandbox / "new"):
                shutil.rmtree(p, ignore_errors=True)
    return tally


def _param_value(rng):
    value = random_value(rng)
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 2**63:
        sign = 1 if value > 0 else -1   # math.copysign/float() overflow on a 400-digit int
        if rng.random() < 0.5:
            value = float(value) if abs(value) < 10**308 else sign * math.inf
        else:
            value = sign * (2**63 - 1)
    if isinstance(value, list):   # rclpy arrays are homogeneous
        value = [str(v) for v in value] if rng.random() < 0.5 else [float(len(str(v))) for v in value]
    if isinstance(value, dict) or value is None:
        value = str(value)
    return value


def fuzz_params(rng, n: int, sandbox: Path) -> Tally:
    """Live values through ``set_parameters`` (the ROS parameter services' code path), then start-up
    values through ``--ros-args -p`` on freshly built nodes (1 in 50)."""
    import rclpy
    from rclpy.parameter import Parameter

    from hdd_spindle_sim.nodes._main import ROS_ARGUMENT_ERRORS
    from hdd_spindle_sim.nodes.simulation import SimulationNode
    from hdd_spindle_sim.nodes.sweep import SweepNode

    tally = Tally("params")
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    base_args = ["--ros-args", "--log-level", "fatal", "-p", f"config_file:={EX1}", "-p", "autostart:=false"]
    makers = {"sim": SimulationNode, "sweep": SweepNode}
    nodes = {k: make(context=context, cli_args=base_args) for k, make in makers.items()}
    names = {k: [p for p in node.list_parameters([], 0).names if p != "use_sim_time"] for k, node in nodes.items()}
    before = _tree(sandbox)
    n_startup = max(1, n // 50)
    for i in range(n - n_startup):
        which = str(rng.choice(list(nodes)))
        name = str(rng.choice(names[which]))
        try:
            param = Parameter(name, value=_param_value(rng))
        except (TypeError, ValueError, OverflowError):   # rclpy's own constructor refuses it: not our code
            continue
        try:
            result = nodes[which].set_parameters([param])[0]
        except Exception as err:  # noqa: BLE001
            tally.fail(f"traceback {type(err).__name__}", (which, name, param.value), traceback.format_exc())
            continue
        if result.successful:
            tally.counts["accepted"] += 1
        elif "\n" in result.reason or name not in result.reason.split("=")[0]:
            tally.fail("refusal does not name the field in one line", (which, name, param.value), result.reason)
        else:
            tally.counts["refused"] += 1
    for i in range(n_startup):
        which = str(rng.choice(list(nodes)))
        name = str(rng.choice(names[which]))
        value = yaml.safe_dump(_param_value(rng), default_flow_style=True, width=10**6).strip().removesuffix("\n...")
        args = base_args + ["-p", f"{name}:={value}"]
        try:
            node = makers[which](context=context, cli_args=args)
            node.destroy_node()
            tally.counts["accepted"] += 1
        except (SpindleSimError, *ROS_ARGUMENT_ERRORS) as err:   # what nodes/_main.run_node prints as one line
            tally.refused(err, args)
        except Exception as err:  # noqa: BLE001
            tally.fail(f"startup traceback {type(err).__name__}", args, traceback.format_exc())
    for node in nodes.values():
        node.destroy_node()
    rclpy.try_shutdown(context=context)
    if _tree(sandbox) != before:
        tally.fail("wrote on a refusal", "parameters", str(_tree(sandbox)))
    return tally


def _corrupt(rng, good: Path, bag: Path) -> str:
    """Copy the good bag to ``bag`` and damage it; return what was done."""
    shutil.rmtree(bag, ignore_errors=True)
    shutil.copytree(good, bag)
    mcap = next(bag.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    kind = int(rng.integers(0, 8))
    at = int(rng.integers(0, len(data)))
    if kind == 0:
        data = data[:at]
    elif kind == 1:
        for i in rng.integers(0, len(data), rng.integers(1, 20)):
            data[int(i)] ^= 1 << int(rng.integers(0, 8))
    elif kind == 2:
        span = int(rng.integers(1, 5000))
        data[at:at + span] = rng.integers(0, 256, len(data[at:at + span]), dtype=np.uint8).tobytes()
    elif kind == 3:
        del data[at:at + int(rng.integers(1, 5000))]
    elif kind == 4:
        data[at:at] = rng.integers(0, 256, int(rng.integers(1, 500)), dtype=np.uint8).tobytes()
    elif kind == 5:   # metadata.yaml damaged or replaced
        meta = bag / "metadata.yaml"
        text = meta.read_text()
        meta.write_text(str(rng.choice([text[: int(rng.integers(0, len(text)))], yaml.safe_dump(random_value(rng)),
                                        text.replace("mcap", "sqlite3"), text.replace("_0.mcap", "_1.mcap"), ""])))
    elif kind == 6:   # the length field of a record
        i = int(rng.integers(8, max(9, len(data) - 9)))
        lengths = [0, 1, 2**32, 2**63 - 1, 2**64 - 1]
        data[i + 1:i + 9] = lengths[int(rng.integers(0, len(lengths)))].to_bytes(8, "little")
    else:   # the file gone, or empty
        data = bytearray() if rng.random() < 0.5 else None
    if data is None:
        mcap.unlink()
    else:
        mcap.write_bytes(bytes(data))
    return ["truncate", "flip bits", "overwrite span", "delete span", "insert bytes", "metadata.yaml",
            "record length", "file gone or empty"][kind] + f" at {at}"


def fuzz_bags(rng, n: int, sandbox: Path) -> Tally:
    """Summarize every damaged bag (bag_summary), decode 1 in 4 (read_bag), and run 1 in 50 through
    analyze_bag into an output directory."""
    from analysis._offline_rig import short_config, write_offline_bag
    from hdd_spindle_sim.io.bag import bag_summary, read_bag
    from hdd_spindle_sim.rig.replay import analyze_bag

    tally = Tally("bags")
    good = sandbox / "good"
    write_offline_bag(good, short_config(records_s=0.02, speeds_rpm=(0.0, 5850.0)), chunk_size=8 * 1024)
    bag, out = sandbox / "bag", sandbox / "out"
    for i in range(n):
        what = _corrupt(rng, good, bag)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                bag_summary(bag)
                if i % 4 == 0:   # decoding every message is the slow part
                    for _ in read_bag(bag):
                        pass
                if i % 50 == 0:
                    analyze_bag(bag, out, plots=False)
                    shutil.rmtree(out)
            tally.counts["accepted"] += 1
        except SpindleSimError as err:
            tally.refused(err, what)
            if out.exists() and any(out.iterdir()):
                tally.fail("wrote on a refusal", what, str(_tree(out)))
            shutil.rmtree(out, ignore_errors=True)
        except Exception as err:  # noqa: BLE001
            tally.fail(f"traceback {type(err).__name__}", what, traceback.format_exc())
            shutil.rmtree(out, ignore_errors=True)
    return tally


KINDS = {"configs": fuzz_configs, "set": fuzz_overrides, "cli": fuzz_cli, "params": fuzz_params, "bags": fuzz_bags}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=10000, help="cases per kind (cli: a fifth of it)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", default=",".join(KINDS), help="comma-separated kinds: " + ", ".join(KINDS))
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"fuzz_inputs: seed {args.seed}, {args.n} cases per kind, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}")
    failures = 0
    for kind in args.only.split(","):
        with tempfile.TemporaryDirectory(prefix=f"fuzz_{kind}_") as tmp:
            n = args.n // 5 if kind == "cli" else args.n
            failures += KINDS[kind](rng, n, Path(tmp)).report()
    print(f"fuzz_inputs: {failures} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
