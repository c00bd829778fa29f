"""Flash, RAM and stack of the Cortex-M4F replay image, written into BENCHMARKS.md.

    make firmware firmware-host && python benchmarks/firmware_report.py     (= make firmware-report)

Reads build/firmware/: the ELF (arm-none-eabi-size -A, arm-none-eabi-nm,
arm-none-eabi-objdump), the link map (which object or archive member each
input section came from), and the -fstack-usage / -fcallgraph-info=su files
(.su, .ci) of every compiled object; runs the image once under QEMU and the
host's double build once, and replaces the section between
<!-- firmware:begin --> and <!-- firmware:end --> of BENCHMARKS.md (the rest
of the file is kept).

  * flash = .isr_vector + .text + .rodata + .replay + .ARM.* + .data (its load
    image); RAM = .data + .bss, the controller's state (tr_controller) beside it
    (the linker script's stack reservation is listed apart).
    The recorded flight (.replay: replay_meas, replay_ref, replay_t,
    replay_params, a test fixture) is reported on its own, and the 64 KB
    target applies to the image without it.
  * by component: the link map's input files. The controller's objects are linked with LTO
    (firmware.mk: FW_LTO), so the map holds one ltrans object for all of them: its input
    sections (a function or a table each) are given to the source file that defines them (the
    ltrans stage's .su for functions, the definition in the sources for tables). Newlib's
    archive members are not LTO'd and keep their names; the harness is compiled outside LTO.
  * deepest stack chain: the longest path from main through the call graph of
    the .ci files, summing the frames of the .su data (with LTO the controller's are those of
    the link's ltrans stage, written next to the ELF); functions compiled
    elsewhere (newlib's libm and libc, libgcc) get their frame from the
    prologue in the disassembly (push/stmdb, vpush, sub sp) and their callees
    from its bl/b instructions. An indirect call or a dynamic frame would make
    the bound incomplete; both are reported.
  * instructions of a control step: the image once more under QEMU with
    -icount shift=0 (replay_io.QEMU_ICOUNT), SysTick read around every
    tr_controller_step and converted by a loop of known length (replay.c).
  * before and after: the same figures of the image built from BASE_REV's
    cpp/ and generated/ with this harness (make firmware-base), beside this
    one's, against the budgets below (tests/test_firmware.py checks them).
"""
from __future__ import annotations

import re
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "firmware"))
import replay_io  # noqa: E402

BENCH = ROOT / "BENCHMARKS.md"
BEGIN, END = "<!-- firmware:begin -->", "<!-- firmware:end -->"
FW = ROOT / "build" / "firmware"
ELF = FW / "tiltmrac_fw.elf"
MAP = FW / "tiltmrac_fw.map"
HOST = FW / "replay_host"
OBJ = FW / "obj"
FLASH_TARGET = 64 * 1024
#: The budgets (tests/test_firmware.py checks them): the controller's objects in flash; the
#: image without the recorded flight; RAM (.data + .bss) plus the linker's stack reservation.
CONTROLLER_FLASH_BUDGET = 20 * 1024
IMAGE_FLASH_BUDGET = 30 * 1024
RAM_STACK_BUDGET = 12 * 1024
#: The clock of the Pixhawk-class target the instruction counts are converted at (STM32F4/F7
#: Cortex-M4F at 168 MHz), taking one instruction a cycle: a lower bound on its time.
TARGET_HZ = 168e6
#: The "before" of the before/after table: the sources this work started from, built with
#: the same harness (make firmware-base: build/firmware-base/).
BASE_REV = "98732fe"
BASE = ROOT / "build" / "firmware-base" / "src" / "build" / "firmware"

FLASH_SECTIONS = (".isr_vector", ".text", ".rodata", ".replay", ".ARM.extab", ".ARM.exidx", ".data")
RAM_SECTIONS = (".data", ".bss")


def run(cmd: list[str], **kw) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT, **kw).stdout


# ---------------------------------------------------------------------------
# sizes


def section_sizes(elf: Path = ELF) -> dict[str, int]:
    out = {}
    for line in run(["arm-none-eabi-size", "-A", str(elf)]).splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0].startswith(".") and parts[1].isdigit():
            out[parts[0]] = int(parts[1])
    return out


def memory(elf: Path = ELF) -> dict[str, int]:
    s = section_sizes(elf)
    flash = sum(s.get(n, 0) for n in FLASH_SECTIONS)
    return {"flash": flash, "replay": s.get(".replay", 0), "flash_without_replay": flash - s.get(".replay", 0),
            "ram": sum(s.get(n, 0) for n in RAM_SECTIONS), "data": s.get(".data", 0), "bss": s.get(".bss", 0),
            "stack_reserved": s.get(".stack", 0), "text": s.get(".text", 0), "rodata": s.get(".rodata", 0)}


#: An object the link-time optimizer wrote (gcc's ltrans stage: /tmp/ccXXXXXX.ltrans0.ltrans.o in the map).
LTRANS = re.compile(r"\.ltrans\d+\.ltrans\.o$")
#: What map_contributions appends to the source object an ltrans input section is given to.
LTO_MARK = " (LTO)"


def map_entries(map_path: Path = MAP) -> list[tuple[str, str, str, int]]:
    """(output section, input section, input file, bytes) of every allocated input section of the map."""
    text = map_path.read_text()
    start = text.index("Linker script and memory map")
    end = text.find("Cross Reference Table", start)
    body = text[start:end if end > 0 else None].splitlines()
    rows = []
    out_sec = None
    pending = None   # an input section name alone on its line; its address/size/file follow
    entry = re.compile(r"^\s+(0x[0-9a-f]+)\s+(0x[0-9a-f]+)\s+(\S.*)$")
    for line in body:
        if not line.strip():
            continue
        if not line.startswith(" "):
            out_sec = line.split()[0]
            pending = None
            continue
        if out_sec not in FLASH_SECTIONS + RAM_SECTIONS:
            continue
        m = re.match(r"^ (\*fill\*|\S+)\s+(0x[0-9a-f]+)\s+(0x[0-9a-f]+)(?:\s+(\S.*))?$", line)
        if m:
            name, size, where = m.group(1), int(m.group(3), 16), m.group(4) or ""
            rows.append((out_sec, name, where if name != "*fill*" else "*fill*", size))
            pending = None
            continue
        m = re.match(r"^ (\S+)$", line)
        if m and not line.startswith("  "):
            pending = m.group(1)
            continue
        m = entry.match(line)
        if m and pending is not None:
            rows.append((out_sec, pending, m.group(3).strip(), int(m.group(2), 16)))
            pending = None
    return rows


def is_lto(map_path: Path = MAP) -> bool:
    """Whether the image was linked with LTO (an ltrans object among the map's input files)."""
    return any(LTRANS.search(where) for _, _, where, _ in map_entries(map_path))


def map_contributions(map_path: Path = MAP) -> dict[str, dict[str, int]]:
    """Bytes each input file (object or archive member) places in each allocated output section.

    With LTO the controller's and the harness's code is one ltrans object: its input sections
    (one a function or an object, -ffunction-sections -fdata-sections) are given to the source
    file that defines them (ltrans_sources), as "<source>.o (LTO)"; libraries, the assembled
    startup and the recorded flight (.replay) keep their own names."""
    contrib: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    sources = None
    for out_sec, name, where, size in map_entries(map_path):
        if LTRANS.search(where) and out_sec != ".replay":
            if sources is None:
                sources = ltrans_sources()
            where = f"{Path(sources[section_symbol(name)]).stem}.o{LTO_MARK}"
        contrib[where][out_sec] += size
    return {k: dict(v) for k, v in contrib.items()}


def section_symbol(section: str) -> str:
    """The function or object an input section of -ffunction-sections / -fdata-sections holds, without
    the optimizer's clone suffixes: .text.tr_spd.constprop.0 -> tr_spd, .rodata.main.str1.1 (main's
    string literals) -> main, .text.startup.main -> main."""
    name = re.sub(r"^\.(text\.startup|text\.unlikely|text\.hot|text|rodata|data|bss)\.", "", section)
    return name.split(".")[0]


def ltrans_sources() -> dict[str, str]:
    """name -> the source file (repository-relative) defining it, for everything of the ltrans object:
    functions from the ltrans stage's -fstack-usage file (file:line:col:name), objects (tables, string
    constants) by their definition in firmware/, cpp/ or generated/."""
    out: dict[str, str] = {}
    for su in aux_files(".su"):
        for line in su.read_text().splitlines():
            loc = line.split("\t")[0]
            path, name = loc.split(":")[0], loc.rsplit(":", 1)[-1]
            out.setdefault(name.split(".")[0], path)
    return _DataSources(out)


class _DataSources(dict):
    """ltrans_sources' mapping; a name that is no function is looked up as a definition in the sources."""

    def __missing__(self, name: str) -> str:
        for d in ("firmware", "cpp", "generated"):
            for f in sorted((ROOT / d).glob("*.[ch]")):
                if re.search(rf"\b{re.escape(name)}\b(\s*\[[^]]*\])*\s*(=|REPLAY_SECTION)", f.read_text()):
                    self[name] = f"{d}/{f.name}"
                    return self[name]
        return "?"


#: The harness's objects (firmware/: the replay's main, semihosting, startup and vectors).
HARNESS_OBJECTS = ("replay.o", "semihost.o", "startup.o", "replay_fmt.o", "fw_io.o", "replay_data.o")


def component(where: str) -> str:
    """Which part of the image an input file belongs to."""
    if where == "*fill*":
        return "alignment padding"
    name = Path(where.removesuffix(LTO_MARK).split("(")[0]).name
    if name in ("libm.a",):
        return "newlib libm (float)"
    if name.startswith("libc"):
        return "newlib-nano libc (memcpy, memset, errno)"
    if name.startswith("libgcc"):
        return "libgcc"
    if name in HARNESS_OBJECTS:
        return "harness (replay main, semihosting, startup, vectors)"
    if name.startswith("tr_"):
        return "controller (tr_controller.c, generated kernels, tr_bvls.c)"
    return "other"


def flash_breakdown(contrib) -> tuple[dict[str, int], dict[str, int]]:
    """(bytes per component, bytes per controller object) of flash, the recorded flight apart."""
    comp: dict[str, int] = defaultdict(int)
    objs: dict[str, int] = defaultdict(int)
    for where, secs in contrib.items():
        replay = secs.get(".replay", 0)
        rest = sum(v for k, v in secs.items() if k in FLASH_SECTIONS and k != ".replay")
        if replay:
            comp["recorded flight (.replay: replay_meas, replay_ref, replay_t, replay_params)"] += replay
        if rest:
            c = component(where)
            comp[c] += rest
            if c.startswith("controller"):
                objs[Path(where.removesuffix(LTO_MARK)).name] += rest
    return dict(comp), dict(objs)


# ---------------------------------------------------------------------------
# symbols


DOUBLE_LIBM = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "exp", "exp2",
               "expm1", "log", "log2", "log10", "log1p", "sqrt", "cbrt", "hypot", "pow", "fabs", "fmin", "fmax",
               "floor", "ceil", "round", "lround", "trunc", "rint", "lrint", "nearbyint", "fmod", "remainder",
               "copysign", "nan", "ldexp", "frexp", "modf", "scalbn", "fma", "finite", "isnan", "isinf",
               "__ieee754_sqrt", "__ieee754_pow", "__ieee754_atan2", "__ieee754_rem_pio2", "__kernel_sin",
               "__kernel_cos", "__kernel_tan", "__kernel_rem_pio2"}
FORBIDDEN = {"malloc", "free", "calloc", "realloc", "_malloc_r", "_free_r", "_sbrk", "_sbrk_r", "printf",
             "sprintf", "snprintf", "vprintf", "vsnprintf", "_printf_r", "_vfprintf_r", "puts", "fputs", "_write"}


def symbols(elf: Path = ELF) -> set[str]:
    names = set()
    for line in run(["arm-none-eabi-nm", str(elf)]).splitlines():
        parts = line.split()
        if parts:
            names.add(parts[-1])
    return names


def symbol_sizes(elf: Path = ELF) -> dict[str, int]:
    """Bytes of every sized symbol of the image (arm-none-eabi-nm -S)."""
    out = {}
    for line in run(["arm-none-eabi-nm", "-S", str(elf)]).splitlines():
        parts = line.split()
        if len(parts) == 4:
            out[parts[3]] = int(parts[1], 16)
    return out


#: The firmware's tr_controller (firmware/replay.c: static tr_controller controller).
STATE_SYMBOL = "controller"


def double_arithmetic(names: set[str]) -> list[str]:
    return sorted(n for n in names if n.startswith("__aeabi_d") or n in DOUBLE_LIBM
                  or n in {"__aeabi_f2d", "__aeabi_i2d", "__aeabi_ui2d", "__aeabi_l2d", "__aeabi_ul2d"})


# ---------------------------------------------------------------------------
# stack


def _count_regs(reglist: str) -> tuple[int, int]:
    """(core registers, bytes of FP registers) in a register list such as {r4-r7, lr} or {d8-d9}."""
    core = fp = 0
    for item in reglist.strip("{} ").split(","):
        item = item.strip()
        if not item:
            continue
        m = re.match(r"([rsd])(\d+)-[rsd](\d+)$", item)
        if m:
            n = int(m.group(3)) - int(m.group(2)) + 1
            kind = m.group(1)
        else:
            n, kind = 1, {"s": "s", "d": "d"}.get(item[0], "r")
        if kind == "r":
            core += n
        else:
            fp += n * (8 if kind == "d" else 4)
    return core, fp


def disassembly_frames(elf: Path = ELF) -> dict[str, tuple[int, set[str]]]:
    """name -> (frame bytes: its push/stmdb sp!/vpush/sub sp, names called with bl / branched to)."""
    text = run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", str(elf)])
    funcs: dict[str, tuple[int, set[str]]] = {}
    cur, frame, calls = None, 0, set()
    head = re.compile(r"^[0-9a-f]+ <([^>]+)>:$")
    for line in text.splitlines():
        m = head.match(line)
        if m:
            if cur is not None:
                funcs[cur] = (frame, calls)
            cur, frame, calls = m.group(1), 0, set()
            continue
        if cur is None or "\t" not in line:
            continue
        parts = line.split("\t")
        if len(parts) < 2:
            continue
        op = parts[1].strip()
        args = parts[2].strip() if len(parts) > 2 else ""
        # every stack-allocating instruction of the function counts (shrink-wrapping puts the
        # prologue after early returns; summing several paths' prologues over-estimates, safely)
        if op in ("push", "push.w") or (op in ("stmdb", "stmdb.w") and args.startswith("sp!")):
            core, fp = _count_regs(args[args.index("{"):args.index("}") + 1])
            frame += 4 * core + fp
        elif op in ("vpush", "vpush.64", "vpush.32") or (op.startswith("vstmdb") and args.startswith("sp!")):
            _, fp = _count_regs(args[args.index("{"):args.index("}") + 1])
            frame += fp
        elif op in ("sub", "sub.w", "subw", "subs") and args.replace(" ", "").startswith("sp,sp,#") \
                or op in ("sub", "sub.w", "subw") and re.match(r"sp,\s*#", args):
            m2 = re.search(r"#(\d+)", args)
            if m2:
                frame += int(m2.group(1))
        if op in ("bl", "blx", "b", "b.w", "b.n"):
            m2 = re.search(r"<([^>+]+)>", args)
            if m2 and m2.group(1) != cur:
                calls.add(m2.group(1))
    if cur is not None:
        funcs[cur] = (frame, calls)
    return funcs


def linked_objects(map_path: Path = MAP) -> list[Path]:
    """The objects of build/firmware/obj that the link loaded (LOAD lines of the map)."""
    out = []
    for line in map_path.read_text().splitlines():
        if line.startswith("LOAD ") and line.endswith(".o"):
            path = ROOT / line[5:].strip()
            if path.parent == map_path.parent / "obj":
                out.append(path)
    return out


def is_lto_object(obj: Path) -> bool:
    """Whether an object holds GIMPLE for the link-time optimizer (-flto) rather than code."""
    return b".gnu.lto_" in obj.read_bytes()


def aux_files(suffix: str, map_path: Path = MAP) -> list[Path]:
    """The .su or .ci files of the compiled code: those of every linked object compiled to code
    (startup.o, assembled, has none) and, with LTO, those of the link's ltrans stage (firmware.mk:
    -dumpdir, next to the ELF) for the objects compiled to GIMPLE, whose own are none or stale."""
    files = [o.with_suffix(suffix) for o in linked_objects(map_path)
             if o.with_suffix(suffix).exists() and not is_lto_object(o)]
    if is_lto(map_path):
        ltrans = sorted(map_path.parent.glob(f"{map_path.stem}.ltrans*.ltrans{suffix}"))
        if not ltrans:
            raise SystemExit(f"{map_path}: linked with LTO but no {map_path.stem}.ltrans*{suffix} beside it")
        files += ltrans
    return files


def call_graph():
    """Nodes {title: (name, frame bytes, qualifier, file)} and edges {title: {titles}} of the .ci files."""
    nodes: dict[str, tuple[str, int, str, str]] = {}
    edges: dict[str, set[str]] = defaultdict(set)
    node_re = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
    edge_re = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
    for ci in aux_files(".ci"):
        for line in ci.read_text().splitlines():
            m = node_re.search(line)
            if m:
                title, label = m.group(1), m.group(2)
                parts = label.split("\\n")
                m2 = re.search(r"(\d+) bytes \(([^)]*)\)", label)
                if m2:
                    nodes[title] = (parts[0], int(m2.group(1)), m2.group(2), parts[1] if len(parts) > 1 else "")
                continue
            m = edge_re.search(line)
            if m:
                edges[m.group(1)].add(m.group(2))
    return nodes, edges


def deepest_chain(root: str = "main"):
    """(total bytes, [(name, frame, where the frame comes from)], notes) of the deepest call chain."""
    nodes, edges = call_graph()
    disasm = disassembly_frames()
    notes: set[str] = set()

    def key_frame(title: str):
        if title in nodes:
            name, frame, qual, _ = nodes[title]
            if qual != "static":
                notes.add(f"{name}: {qual} frame")
            return name, frame, "su", edges.get(title, set())
        name = title.split(":")[-1]
        if name == "__indirect_call":
            notes.add("an indirect call (its callee is not known statically)")
            return name, 0, "?", set()
        if name in disasm:
            frame, calls = disasm[name]
            return name, frame, "disasm", calls
        notes.add(f"{name}: no frame information")
        return name, 0, "?", set()

    memo: dict[str, tuple[int, list]] = {}
    active: set[str] = set()

    def walk(title: str):
        if title in memo:
            return memo[title]
        if title in active:
            notes.add(f"recursion through {title}")
            return 0, []
        active.add(title)
        name, frame, src, callees = key_frame(title)
        best, best_chain = 0, []
        for c in sorted(callees):
            total, chain = walk(c)
            if total > best:
                best, best_chain = total, chain
        active.discard(title)
        memo[title] = (frame + best, [(name, frame, src)] + best_chain)
        return memo[title]

    total, chain = walk(root)
    return total, chain, sorted(notes)


def largest_frames(n: int = 6) -> list[tuple[str, int]]:
    rows = []
    for su in aux_files(".su"):
        for line in su.read_text().splitlines():
            loc, size, _qual = line.rsplit("\t", 2)
            rows.append((loc.rsplit(":", 1)[-1], int(size)))
    return sorted(rows, key=lambda r: -r[1])[:n]


# ---------------------------------------------------------------------------
# the commands, the tools


def build_commands() -> tuple[str, str]:
    """The exact compile line of tr_controller.c and the link line, from make's dry run."""
    out = run(["make", "-n", "-B", "--no-print-directory", "-f", "firmware/firmware.mk", "FW_INNER=1",
               f"PY={sys.executable}", str(ELF.relative_to(ROOT))])
    compile_line = next(l for l in out.splitlines() if l.startswith("arm-none-eabi-gcc") and "tr_controller.c" in l)
    link_line = next(l for l in out.splitlines() if l.startswith("arm-none-eabi-gcc") and " -T " in l)
    return compile_line, link_line


def tool_versions() -> tuple[str, str]:
    gcc = run(["arm-none-eabi-gcc", "--version"]).splitlines()[0]
    qemu = run(["qemu-system-arm", "--version"]).splitlines()[0]
    return gcc, qemu


def icount_run(elf: Path = ELF) -> replay_io.Replay:
    """The image under QEMU with -icount shift=0: its C and CALIB lines count instructions."""
    fw = subprocess.run(replay_io.QEMU_ICOUNT + ["-kernel", str(elf)], capture_output=True, text=True,
                        timeout=300, stdin=subprocess.DEVNULL)
    if fw.returncode != 0:
        raise SystemExit(f"{elf}: the image exited with {fw.returncode} under -icount: {fw.stderr[-500:]}")
    rep = replay_io.parse(fw.stdout)
    if not rep.instructions():
        raise SystemExit(f"{elf}: the image printed no step clock (C lines) or no CALIB line")
    return rep


def figures(elf: Path, map_path: Path) -> dict:
    """The before/after figures of one image: flash, RAM, stack, instructions of a step."""
    mem = memory(elf)
    _, objs = flash_breakdown(map_contributions(map_path))
    rep = icount_run(elf)
    ins = sorted(rep.instructions()[1:])   # step 0 starts the filters: the others are the steady step
    return {"controller": sum(objs.values()), "beta": objs.get("tr_beta_given.o", objs.get("tr_beta.o", 0)),
            "image": mem["flash_without_replay"], "ram": mem["ram"], "stack_reserved": mem["stack_reserved"],
            "stack_used": rep.stack, "ram_stack": mem["ram"] + mem["stack_reserved"],
            "ins_median": ins[len(ins) // 2], "ins_max": ins[-1], "calib": rep.calib, "n_steps": len(ins)}


def before_after() -> list[str]:
    """Markdown table of the figures of the BASE_REV image against this one."""
    base_elf, base_map = BASE / "tiltmrac_fw.elf", BASE / "tiltmrac_fw.map"
    if not base_elf.exists():
        raise SystemExit(f"missing {base_elf}: run `make firmware-base` first")
    if is_lto(base_map):
        raise SystemExit(f"{base_map}: the before is built without LTO, as {BASE_REV} was (make firmware-base)")
    a, b = figures(base_elf, base_map), figures(ELF, MAP)
    us = lambda n: f"{n / TARGET_HZ * 1e6:.1f} µs"
    rows = [("controller flash (its objects, from the link map)", "controller", f"≤ {CONTROLLER_FLASH_BUDGET}"),
            ("&nbsp;&nbsp;of which β (`tr_beta_given.o`, D-36; `tr_beta.o` before; with LTO what stays out of "
             "line, the rest inlined into the step)", "beta", ""),
            ("image flash without the recorded flight", "image", f"≤ {IMAGE_FLASH_BUDGET}"),
            ("RAM (data + bss)", "ram", ""),
            ("stack reserved by the linker script", "stack_reserved", ""),
            ("stack used under QEMU (high-water mark)", "stack_used", ""),
            ("RAM + reserved stack", "ram_stack", f"≤ {RAM_STACK_BUDGET}")]
    L = [f"Before (`{BASE_REV}`, built by `make firmware-base` with this harness) and after:", "",
         "| figure | before | after | budget |", "|---|---:|---:|---|"]
    for label, key, budget in rows:
        met = "" if not budget else (" (yes)" if b[key] <= int(budget[2:]) else " (**no**)")
        L.append(f"| {label} | {a[key]} | {b[key]} | {budget}{met} |")
    for label, key in (("ARM instructions of one control step, median", "ins_median"),
                       ("ARM instructions of one control step, largest", "ins_max")):
        L.append(f"| {label} | {a[key]:.0f} ({us(a[key])}) | {b[key]:.0f} ({us(b[key])}) | |")
    n, ticks = b["calib"]
    L += ["", f"Instructions counted by QEMU (`-icount shift=0`: the virtual clock advances one nanosecond "
              f"per guest instruction) through SysTick read around each `tr_controller_step` of the replay "
              f"(steps 1-{b['n_steps']} of the recorded flight; step 0 left out); the SysTick ticks are converted "
              f"by a calibration loop of exactly {2 * n} instructions (`subs`/`bne`), {ticks} ticks "
              f"({2 * n / ticks:.3f} instructions a tick, so ±{2 * n / ticks:.0f} instructions a reading). "
              f"µs at {TARGET_HZ / 1e6:.0f} MHz take one instruction a cycle (a Cortex-M4F needs more for "
              f"loads, branches and divisions, and flash wait states beside): a lower bound on the time."]
    return L


def replay_run():
    """Run the image under QEMU and the host build; (seconds, fw Replay, host Replay)."""
    t0 = time.perf_counter()
    fw = subprocess.run(replay_io.QEMU + ["-kernel", str(ELF)], capture_output=True, text=True, timeout=120,
                        stdin=subprocess.DEVNULL)
    seconds = time.perf_counter() - t0
    if fw.returncode != 0:
        raise SystemExit(f"the image exited with {fw.returncode}: {fw.stdout[-500:]} {fw.stderr[-500:]}")
    host = subprocess.run([str(HOST)], capture_output=True, text=True, check=True, timeout=60)
    return seconds, replay_io.parse(fw.stdout), replay_io.parse(host.stdout)


# ---------------------------------------------------------------------------


def render() -> str:
    mem = memory()
    comp, objs = flash_breakdown(map_contributions())
    names = symbols()
    dbl = double_arithmetic(names)
    bad = sorted(names & FORBIDDEN)
    map_text = MAP.read_text()
    map_bad = sorted({w for w in FORBIDDEN if re.search(rf"\b{re.escape(w)}\b", map_text)})
    total, chain, notes = deepest_chain()
    compile_line, link_line = build_commands()
    gcc, qemu = tool_versions()
    seconds, fw, host = replay_run()
    diffs = replay_io.compare(fw, host, replay_io.RTOL, replay_io.ATOL)
    status_same = sum(a == b for a, b in zip(fw.status, host.status))
    n_ctrl = len([o for o in linked_objects() if o.name.startswith("tr_")])
    lto = is_lto()

    L = ["## Firmware: the controller on a Cortex-M4F (`make firmware`)", ""]
    L.append(f"Measured by `benchmarks/firmware_report.py` (`make firmware-report`) on "
             f"`build/firmware/tiltmrac_fw.elf`, the float build (`casadi_real` = float) of the whole "
             f"controller (`cpp/tr_controller.c` and the {n_ctrl - 2} generated kernels it calls, "
             f"`cpp/tr_bvls.c`) with the replay harness of `firmware/`."
             + (" The controller's objects are linked with link-time optimization (`-flto`, one partition: "
                "gcc optimizes them as one unit at the link, inlining across the kernels); the harness "
                "(`replay.c`, `semihost.c`, `startup.S`) is compiled and linked outside it." if lto else ""))
    L.append("")
    L.append(f"Compiler: `{gcc}`; newlib-nano; emulator: `{qemu}`.")
    L.append("")
    L.append("Compile (every controller object; here `tr_controller.c`) and link:")
    L.append("")
    L.append("```sh")
    L.append(compile_line)
    L.append(link_line)
    L.append("```")
    L.append("")
    ok = "yes" if mem["flash_without_replay"] < FLASH_TARGET else "**no**"
    L.append("| what | bytes | target |")
    L.append("|---|---:|---|")
    L.append(f"| flash (text + data) of the image without the recorded flight | {mem['flash_without_replay']} "
             f"| < {FLASH_TARGET} ({ok}) |")
    L.append(f"| flash (text + data) of the whole image, recorded flight included | {mem['flash']} | |")
    L.append(f"| &nbsp;&nbsp;of which the recorded flight (`.replay`, {fw.n} samples) | {mem['replay']} | |")
    L.append(f"| RAM (data + bss) | {mem['ram']} ({mem['data']} + {mem['bss']}) | |")
    L.append(f"| &nbsp;&nbsp;of which the controller's state (`tr_controller`) | "
             f"{symbol_sizes().get(STATE_SYMBOL, 0)} | |")
    L.append(f"| deepest stack chain from `main` (static, -fstack-usage) | {total} | |")
    L.append(f"| stack used under QEMU (painted stack, high-water mark) | {fw.stack} | |")
    L.append(f"| stack reserved by the linker script | {mem['stack_reserved']} | |")
    L.append("")
    L += before_after()
    L.append("")
    L.append("Deepest stack chain (frame bytes; `su`: -fstack-usage"
             + (" of the objects and of the LTO link's ltrans stage" if lto else "")
             + ", `disasm`: prologue of a library function): " + " → ".join(f"`{n}` {f}" + (" (disasm)" if s == "disasm" else "")
                                         for n, f, s in chain) + f" = {total} bytes.")
    if notes:
        L.append("Caveats of the static bound: " + "; ".join(notes) + ".")
    L.append("Largest frames: " + ", ".join(f"`{n}` {s}" for n, s in largest_frames()) + ".")
    L.append("")
    L.append("Flash by component (from the link map):")
    L.append("")
    L.append("| component | bytes |")
    L.append("|---|---:|")
    for c, b in sorted(comp.items(), key=lambda kv: -kv[1]):
        L.append(f"| {c} | {b} |")
    L.append("")
    L.append(("Controller by source file (with LTO the link map knows one ltrans object: each of its "
              "functions and tables is counted with the file defining it, code inlined into another "
              "function with that function's file, so a kernel inlined whole has no entry): " if lto
              else "Controller objects: ") + ", ".join(f"`{o}` {b}" for o, b in sorted(objs.items(), key=lambda kv: -kv[1]))
             + ".")
    L.append("")
    L.append(f"Symbol table: double-precision helpers or double libm calls: "
             f"{', '.join(dbl) if dbl else 'none'} (no `__aeabi_d*`); malloc/free/printf/_sbrk in the "
             f"symbols: {', '.join(bad) if bad else 'none'}; in the link map: {', '.join(map_bad) if map_bad else 'none'}.")
    L.append("")
    worst = {}
    for d in diffs:
        if d.name not in worst or d.rel > worst[d.name].rel:
            worst[d.name] = d
    L.append(f"QEMU run (`make firmware-run`, mps2-an386, semihosting): {len(fw.steps)} steps in "
             f"{seconds:.2f} s wall time (emulated, not a cycle count); identical status at "
             f"{status_same}/{len(fw.steps)} steps. Worst norm-wise relative difference from the host's double "
             f"build of the same replay, per output (check: ≤ {replay_io.RTOL:g} + floor): "
             + ", ".join(f"{n} {w.rel:.1e}" for n, w in worst.items()) + ".")
    return "\n".join(L)


def write(section: str) -> None:
    """Replace the marked section of BENCHMARKS.md (section without its markers), or append it."""
    from machine import write_section
    write_section(f"{BEGIN}\n{section}\n{END}\n", BEGIN, END, BENCH)


def main() -> None:
    missing = [p for p in (ELF, MAP, HOST) if not p.exists()]
    if missing:
        raise SystemExit(f"missing {', '.join(map(str, missing))}: run `make firmware firmware-host` first")
    section = render()
    write(section)
    print(section)


if __name__ == "__main__":
    main()
