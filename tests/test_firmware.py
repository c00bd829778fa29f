"""The float controller as Cortex-M4F firmware, built, inspected and run under QEMU.

1. `make firmware firmware-host` builds build/firmware/tiltmrac_fw.elf (arm-none-eabi-gcc,
   -mcpu=cortex-m4 -mfloat-abi=hard -mfpu=fpv4-sp-d16, casadi_real = float) and the host's
   double build of the same replay (tools/ensure-toolchain.sh installs the toolchain where it
   is missing; the tests skip, saying why, only if that install fails).
2. No double-precision arithmetic: no __aeabi_d* helper and no double libm function in the
   image's symbol table, nor among the undefined symbols of any controller object; no malloc,
   free, printf or _sbrk in the symbols or the link map.
3. The image runs under qemu-system-arm (mps2-an386, semihosting) and every output vector of
   every step matches the host's double build within 1e-3 relative (norm-wise, with the
   floors of firmware/replay_io.py); the status codes are identical wherever they do not
   depend on rounding.
4. Flash (text + data) of the image without the recorded flight < 64 KB; the budgets of
   benchmarks/firmware_report.py: the controller's objects, the image without the recorded
   flight, RAM plus the linker's stack reservation.
5. Under QEMU with -icount the image counts the instructions of every control step
   (SysTick around tr_controller_step, a calibration loop of known length), and the
   commands it prints are those of the plain run.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tiltmrac.interface import STATUS_BITS, STATUS_ERROR_MASK

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "firmware"))
sys.path.insert(0, str(ROOT / "benchmarks"))
import firmware_report as report  # noqa: E402
import make_replay  # noqa: E402
import replay_io  # noqa: E402

FW = ROOT / "build" / "firmware"
ELF, MAP, HOST = FW / "tiltmrac_fw.elf", FW / "tiltmrac_fw.map", FW / "replay_host"

# tr_cmd.status bits, as derive/interface.py declares them
WARN_THRUST_SATURATED, WARN_TILT_SATURATED, WARN_UNREALIZED, WARN_LOW_THRUST = (
    STATUS_BITS[k] for k in ("THRUST_SATURATED", "TILT_SATURATED", "UNREALIZED", "LOW_THRUST"))
WARN_BARRIER_STEP, WARN_BARRIER_SUBSTEP, WARN_OUTSIDE_BARRIER = (
    STATUS_BITS[k] for k in ("BARRIER_STEP", "BARRIER_SUBSTEP", "OUTSIDE_BARRIER"))
ERR_INPUT, ERR_ATTITUDE = STATUS_BITS["ERR_INPUT"], STATUS_BITS["ERR_ATTITUDE"]
ERR_MASK = STATUS_ERROR_MASK


@pytest.fixture(scope="module")
def built():
    setup = subprocess.run(["bash", "tools/ensure-toolchain.sh"], cwd=ROOT, capture_output=True, text=True,
                           timeout=1200)
    if setup.returncode != 0:
        pytest.skip("the Cortex-M toolchain (gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm) "
                    f"is missing and could not be installed: {setup.stderr.strip()[-600:]}")
    build = subprocess.run(["make", "-j2", "--no-print-directory", "firmware", "firmware-host",
                            f"PY={sys.executable}"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, f"make firmware failed:\n{build.stdout[-3000:]}\n{build.stderr[-3000:]}"
    assert ELF.exists() and MAP.exists() and HOST.exists()
    return ELF


@pytest.fixture(scope="module")
def replays(built):
    qemu = subprocess.run(replay_io.QEMU + ["-kernel", str(built)], cwd=ROOT, capture_output=True, text=True,
                          timeout=60, stdin=subprocess.DEVNULL)
    assert qemu.returncode == 0, f"the image exited with {qemu.returncode}:\n{qemu.stdout[-2000:]}\n{qemu.stderr[-2000:]}"
    host = subprocess.run([str(HOST)], capture_output=True, text=True, timeout=60)
    assert host.returncode == 0, host.stdout[-2000:] + host.stderr[-2000:]
    return replay_io.parse(qemu.stdout), replay_io.parse(host.stdout)


# ---------------------------------------------------------------------------
# 2. symbols


def test_no_double_arithmetic_in_the_image(built):
    names = report.symbols(built)
    assert not report.double_arithmetic(names), report.double_arithmetic(names)
    assert not [n for n in names if n.startswith("__aeabi_d")]


def test_no_double_arithmetic_in_the_controller_objects(built):
    """Every linked object of generated/ and cpp/ compiled as float: nothing double is called. With
    LTO the objects hold GIMPLE and list the functions it calls (double libm among them, were there
    any), not the helpers code generation adds (__aeabi_d*): the image's symbols cover those."""
    objs = [o for o in report.linked_objects(MAP) if o.name.startswith("tr_")]
    assert any(o.name == "tr_controller.o" for o in objs), [o.name for o in objs]
    out = subprocess.run(["arm-none-eabi-nm", "-u", *map(str, objs)], capture_output=True, text=True,
                         check=True).stdout
    bad, current = {}, None
    for line in out.splitlines():
        if line.endswith(":"):
            current = Path(line[:-1]).name
            continue
        parts = line.split()
        if parts:
            name = parts[-1]
            if name.startswith("__aeabi_d") or name in report.DOUBLE_LIBM or name == "__aeabi_f2d":
                bad.setdefault(current, []).append(name)
    assert not bad, f"double-precision calls in the float build: {bad}"


def test_no_heap_and_no_printf(built):
    names = report.symbols(built)
    assert not names & report.FORBIDDEN, sorted(names & report.FORBIDDEN)
    text = MAP.read_text()
    found = sorted(w for w in report.FORBIDDEN if re.search(rf"\b{re.escape(w)}\b", text))
    assert not found, f"the link map mentions {found}"
    # what the libraries contribute is only float libm, memcpy/memset and errno
    members = re.findall(r"\((lib_a-[\w.-]+\.o)\)", text)
    assert not [m for m in members if re.search(r"malloc|free|printf|sbrk|stdio|write", m)], members


# ---------------------------------------------------------------------------
# 3. QEMU against the host's double build


def test_replay_runs_to_the_end(replays):
    fw, host = replays
    assert fw.real == "f32" and host.real == "f64"
    assert fw.init == 0 and host.init == 0, (fw.init, host.init)
    assert fw.ended and host.ended
    assert fw.steps == list(range(fw.n)) == host.steps and fw.n >= 100
    assert fw.fields == host.fields
    assert {name for name, _ in fw.fields} >= {"T", "alpha", "u", "h", "V", "dtheta_norm"}


def test_outputs_match_the_double_build(replays):
    fw, host = replays
    diffs = replay_io.compare(fw, host, replay_io.RTOL, replay_io.ATOL)
    failed = sorted((d for d in diffs if not d.ok), key=lambda d: -d.err / max(d.tol, 1e-300))
    assert not failed, "float image vs double host: " + "; ".join(
        f"step {d.k} {d.name}: |diff| {d.err:.3g} > tol {d.tol:.3g} (|ref| {d.ref:.3g})" for d in failed[:8])
    worst = max(d.rel for d in diffs)
    assert worst < replay_io.RTOL


def _rounding_sensitive(par, vals) -> int:
    """Warning bits whose decision sits within rounding distance in this step's outputs."""
    near = 0
    tol = 1e-3
    T, alpha, u, h = vals["T"], vals["alpha"], vals["u"], vals["h"][0]
    if any(abs(t) <= tol * par["T_max"] or abs(t - par["T_max"]) <= tol * par["T_max"] for t in T):
        near |= WARN_THRUST_SATURATED | WARN_UNREALIZED
    if any(abs(abs(a) - par["alpha_max"]) <= tol * par["alpha_max"] for a in alpha):
        near |= WARN_TILT_SATURATED | WARN_UNREALIZED
    if abs(u[1]) <= tol * par["m"] * par["g"]:
        near |= WARN_LOW_THRUST
    if abs(h) <= tol * par["h_max"]:
        near |= WARN_OUTSIDE_BARRIER | WARN_BARRIER_STEP | WARN_BARRIER_SUBSTEP
    return near


def test_status_codes_match(replays):
    fw, host = replays
    par = make_replay.params()
    mismatched = []
    for k, a, b, va, vb in zip(fw.steps, fw.status, host.status, fw.values, host.values):
        if (a & ERR_MASK) != (b & ERR_MASK):
            mismatched.append((k, a, b))   # errors never depend on rounding here: exact inputs
        elif a != b:
            loose = _rounding_sensitive(par, va) | _rounding_sensitive(par, vb)
            if (a ^ b) & ~loose:
                mismatched.append((k, a, b))
    assert not mismatched, [(k, hex(a), hex(b)) for k, a, b in mismatched]


def test_the_replay_exercises_the_error_paths(replays):
    fw, host = replays
    for rep in (fw, host):
        assert rep.status[make_replay.INJECT_NAN] & ERR_INPUT
        assert rep.status[make_replay.INJECT_REPEAT_T] & ERR_INPUT
        assert rep.status[make_replay.INJECT_ATTITUDE] & ERR_ATTITUDE
        injected = {make_replay.INJECT_NAN, make_replay.INJECT_REPEAT_T, make_replay.INJECT_ATTITUDE}
        others = [k for k, s in zip(rep.steps, rep.status) if k not in injected and s & ERR_MASK]
        assert not others, others
        # a flight, not a blow-up: most steps nominal, the adaptation moving
        assert sum(s == 0 for s in rep.status) >= 0.9 * rep.n
        assert max(v["dtheta_norm"][0] for v in rep.values) > 0


def test_stack_fits_the_reservation(replays, built):
    fw, _ = replays
    reserved = report.memory(built)["stack_reserved"]
    assert fw.stack is not None and 0 < fw.stack < reserved - 1024, (fw.stack, reserved)


def test_the_static_stack_bound_is_complete_and_reserved(built):
    """The deepest call chain from main (the .su frames along the .ci call graph) has no indirect call,
    recursion or dynamic frame, so it bounds every path the replay could take (the bounded allocation's
    tr_bvls among them, which the recorded flight does not run); the reservation covers it with 512 B.
    With LTO the controller's .su/.ci files are the ltrans stage's (firmware.mk: -dumpdir)."""
    total, chain, notes = report.deepest_chain()
    assert not notes, notes
    assert [name for name, _, _ in chain[:2]] == ["main", "tr_controller_step"], chain
    # the harness's and the controller's frames are the compiler's (-fstack-usage: with LTO those of
    # the link's ltrans stage), never guessed from a prologue: that is for the libraries alone
    guessed = [name for name, _, src in chain if src != "su" and (name == "main" or name.startswith("tr_"))]
    assert not guessed, chain
    assert total + 512 <= report.memory(built)["stack_reserved"], (total, chain)


#: The controller's state (the firmware's static tr_controller, in .bss), bytes: 8,548 in float with the
#: parameters kept once, the step's scratch a union; a guard at the next KiB against growth.
CONTROLLER_STATE_GUARD = 9 * 1024


def test_the_controller_state_is_kept_once(built):
    """tr_controller holds the parameters (4.2 KB in float) once and its scratch as one union: no
    column-major copies of P, M, KP, KD, I, theta_bar, no separate RK4 stage states beside the work."""
    size = report.symbol_sizes(built)[report.STATE_SYMBOL]
    assert size <= CONTROLLER_STATE_GUARD, size


# ---------------------------------------------------------------------------
# 4. size


def test_flash_under_64_kb(built):
    """The whole image fits 64 KB of flash, the recorded flight (.replay, 100 samples, ~20 KB)
    included; the controller + libm + harness alone take ~40 KB."""
    mem = report.memory(built)
    assert mem["replay"] > 0, "the recorded flight is expected in its own .replay section"
    assert mem["flash_without_replay"] < 64 * 1024, mem
    assert mem["flash_without_replay"] + mem["replay"] < 64 * 1024, mem


#: What the image may not grow beyond (bytes): the sizes measured with the controller linked with LTO
#: (firmware.mk: FW_LTO), 19,412 and 29,704 B, rounded up to the next KiB (which is the budget of
#: report, the issue's targets of 20 and 30 KiB: the guards and the budgets coincide).
CONTROLLER_FLASH_GUARD, IMAGE_FLASH_GUARD = 20 * 1024, 30 * 1024


def _controller_objects():
    _, objs = report.flash_breakdown(report.map_contributions(MAP))
    assert "tr_beta_given.o" in objs and "tr_controller.o" in objs, objs
    return objs


def test_controller_flash_within_its_guard(built):
    """The controller's code and constants (tr_controller.c, the generated kernels, tr_bvls.c) in flash."""
    objs = _controller_objects()
    assert sum(objs.values()) <= CONTROLLER_FLASH_GUARD, objs


def test_image_flash_within_its_guard(built):
    mem = report.memory(built)
    assert mem["flash_without_replay"] <= IMAGE_FLASH_GUARD, mem


def test_controller_flash_within_budget(built):
    assert sum(_controller_objects().values()) <= report.CONTROLLER_FLASH_BUDGET


def test_image_flash_within_budget(built):
    mem = report.memory(built)
    assert mem["flash_without_replay"] <= report.IMAGE_FLASH_BUDGET, mem


def test_the_controller_is_linked_with_lto(built):
    """The controller's objects are optimized as one unit at the link (one ltrans object), the
    harness apart; the recorded flight stays in .replay."""
    assert report.is_lto(MAP)
    assert report.memory(built)["replay"] > 0
    entries = report.map_entries(MAP)
    ltrans = {where for _, _, where, _ in entries if report.LTRANS.search(where)}
    assert len(ltrans) == 1, ltrans
    loaded = [o.name for o in report.linked_objects(MAP)]
    assert {"replay.o", "semihost.o", "startup.o"} <= set(loaded), loaded


def test_the_ltrans_flash_is_all_controller(built):
    """With LTO the map knows one ltrans object, not the controller's objects: every one of its input
    sections (a function or a table) is given to the source defining it, and all of them are the
    controller's (cpp/, generated/; the harness is compiled outside LTO). So the controller's flash
    counted by its named functions and tables is the whole of the ltrans object's, the recorded
    flight apart: the two ways of counting it agree."""
    sources = report.ltrans_sources()
    ltrans_flash = 0
    for out_sec, name, where, size in report.map_entries(MAP):
        if report.LTRANS.search(where) and out_sec in report.FLASH_SECTIONS and out_sec != ".replay":
            ltrans_flash += size
            src = sources[report.section_symbol(name)]
            assert src.startswith(("cpp/", "generated/")), (name, src)
    objs = _controller_objects()
    assert ltrans_flash == sum(objs.values()), (ltrans_flash, objs)
    comp, _ = report.flash_breakdown(report.map_contributions(MAP))
    assert "other" not in comp, comp


def test_ram_and_stack_within_budget(built):
    """.data + .bss and the whole stack the linker reserves (not only the part used)."""
    mem = report.memory(built)
    assert mem["stack_reserved"] > 0
    assert mem["ram"] + mem["stack_reserved"] <= report.RAM_STACK_BUDGET, mem


def test_the_image_follows_its_flags(built, tmp_path):
    """Objects and image are remade when the flags change (FW_OPT, FW_LTO on the command line), not
    only when a source does: a stale tree would report another build's sizes. Checked with make -q
    in a copy of the built tree (mtimes kept), which is up to date as built and stale under -O2."""
    q = ["make", "-q", "--no-print-directory", "-f", "firmware/firmware.mk", "FW_INNER=1", f"PY={sys.executable}"]
    targets = [str(p.relative_to(ROOT)) for p in (ELF, FW / "obj" / "tr_controller.o")]
    for i, flags in enumerate(([], ["FW_OPT=-O2"], ["FW_LTO="])):
        tree = tmp_path / str(i)
        for d in ("cpp", "generated", "firmware"):
            shutil.copytree(ROOT / d, tree / d)
        shutil.copytree(FW, tree / "build" / "firmware", ignore=shutil.ignore_patterns("host", "replay_host"))
        for target in targets:
            assert subprocess.run(q + flags + [target], cwd=tree).returncode == (1 if flags else 0), (flags, target)


# ---------------------------------------------------------------------------
# 5. instructions of a step under QEMU -icount


@pytest.fixture(scope="module")
def counted(built):
    return report.icount_run(built)


def test_icount_run_prints_the_same_commands(counted, replays):
    fw, _ = replays
    assert counted.ended and counted.steps == fw.steps
    assert counted.values == fw.values and counted.status == fw.status


def test_every_step_is_counted(counted):
    n, ticks = counted.calib
    # the mps2-an386 SysTick runs at 25 MHz: 40 instructions (ns) a tick under shift=0
    assert 2 * n / ticks == pytest.approx(40, rel=0.01), counted.calib
    ins = counted.instructions()
    assert len(ins) == counted.n
    # a step that runs the law is thousands of instructions (the regressor, beta, the RK4 of
    # 234 entries, the allocation), far below a million; one refused for its input returns early
    full = [x for x, s in zip(ins, counted.status) if not s & ERR_MASK]
    early = [x for x, s in zip(ins, counted.status) if s & ERR_INPUT]
    assert full and all(2_000 < x < 1_000_000 for x in full), (min(full), max(full))
    assert all(x < min(full) for x in early), (early, min(full))
