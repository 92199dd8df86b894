"""The case as an FMI 2.0 co-simulation FMU in plain C (FMI 3.0: test_fmu3.py): it validates, it steps what the
Simulator steps (car bodies driven through its inputs), its state saves, restores and
serialises, a C host with no Python in its process runs it, its own sources rebuild it, and
hostile inputs are errors with a logged message."""

import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from conftest import EXAMPLES, VALID, beside

from pantosim import Simulator, load_case
from pantosim.en50318 import reference_case

fmpy = pytest.importorskip("fmpy")
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="building an FMU needs gcc")

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from pantosim.cosim.fmu import build_fmu  # noqa: E402

EVERY = 5  # communication step in dt


def rigid_case():
    return load_case(EXAMPLES / "paper.toml", ["catenary.n_spans=16", "run.dt=2e-4", "run.speed_kmh=160"])


@pytest.fixture(scope="module")
def rigid(tmp_path_factory):
    path = tmp_path_factory.mktemp("fmu") / "line.fmu"
    case = rigid_case()
    return case, path, build_fmu(case, path)


def open_fmu(path, messages=None, folder=None):
    description = read_model_description(str(path))
    folder = extract(str(path), unzipdir=str(beside(path) if folder is None else folder))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=folder,
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="line")
    if messages is None:
        slave.instantiate()
    else:  # the FMU's messages into the list (kept on the slave, so that the callback outlives the call)
        from fmpy.fmi2 import defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        slave.logged = fmi2CallbackLoggerTYPE(lambda env, name, status, category, text: messages.append(text.decode()))
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = slave.logged
        callbacks.allocateMemory, callbacks.freeMemory = defaultCallbacks.allocateMemory, defaultCallbacks.freeMemory
        slave.instantiate(callbacks=callbacks, loggingOn=True)
    return slave, {v.name: v.valueReference for v in description.modelVariables}, description


def car_body(step, dt):
    """A car-body motion to drive both the FMU and the Simulator: (height m, velocity m/s)."""
    t = step * dt
    return 2e-3 * np.sin(2 * np.pi * 1.5 * t), 2e-3 * 2 * np.pi * 1.5 * np.cos(2 * np.pi * 1.5 * t)


def drive_simulator(case, names, steps, dt):
    """The Simulator driven as a master drives the FMU: the car bodies set at every
    communication point (at step 0 before the static start), then EVERY steps run."""
    sim = Simulator(case, solver="modal")
    for point in range(0, steps - EVERY, EVERY):
        z, v = car_body(point, dt)
        for name in names:
            sim.set_base(name, z, v)  # at step 0: before the static start, which it sets
        sim.advance(steps=EVERY)
    done = sim.result().dataset  # the communication points are every EVERY-th step from 0
    return done.contact_force.values[:, ::EVERY].T, done.head_displacement.values[:, ::EVERY].T


def drive_fmu(path, names, steps, dt):
    slave, vr, _ = open_fmu(path)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    forces, heads, t = [], [], 0.0
    inputs = [vr[f"{n}.car_body_height"] for n in names] + [vr[f"{n}.car_body_velocity"] for n in names]
    outputs = [vr[f"{n}.contact_force"] for n in names], [vr[f"{n}.head_height"] for n in names]
    for point in range(0, steps - EVERY, EVERY):
        z, v = car_body(point, dt)
        slave.setReal(inputs, [z] * len(names) + [v] * len(names))
        if point == 0:  # the static start under the first inputs
            slave.exitInitializationMode()
            forces.append(slave.getReal(outputs[0]))
            heads.append(slave.getReal(outputs[1]))
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=EVERY * dt)
        t += EVERY * dt
        forces.append(slave.getReal(outputs[0]))
        heads.append(slave.getReal(outputs[1]))
    slave.terminate()
    slave.freeInstance()
    return np.array(forces), np.array(heads)


def test_the_fmu_validates_and_ships_its_sources_binary_and_model(rigid):
    case, path, built = rigid
    assert validate_fmu(str(path)) == []
    names = set(zipfile.ZipFile(path).namelist())
    assert {"modelDescription.xml", "binaries/linux64/pantosim_catenary.so", "resources/model.bin",
            "sources/core.c", "sources/fmu2.c", "sources/build.sh", "sources/fmi2Functions.h"} <= names
    description = read_model_description(str(path))
    units = {v.name: v.unit for v in description.modelVariables}
    assert units["leading.contact_force"] == "N" and units["trailing.car_body_height"] == "m"
    assert description.coSimulation.canGetAndSetFMUstate and description.coSimulation.canSerializeFMUstate
    unzipped = extract(str(path), unzipdir=str(beside(path)))
    libraries = subprocess.run(["ldd", f"{unzipped}/binaries/linux64/pantosim_catenary.so"],
                               capture_output=True, text=True).stdout
    needed = {line.split()[0] for line in libraries.splitlines() if "=>" in line}
    assert needed <= {"libm.so.6", "libc.so.6"}, needed  # no Python, nothing else


def test_the_fmu_steps_what_the_simulator_steps_with_the_car_bodies_driven(rigid):
    case, path, built = rigid
    names = [p.name for p in case.pantographs]
    steps = built["steps"]
    expected, expected_heads = drive_simulator(case, names, steps, built["dt"])
    forces, heads = drive_fmu(path, names, steps, built["dt"])
    assert forces.shape == expected.shape and expected.max() > 50.0
    assert np.abs(forces - expected).max() <= 1e-9 * np.abs(expected).max()
    assert np.abs(heads - expected_heads).max() <= 1e-9 * np.abs(expected_heads).max()


@pytest.mark.slow
def test_the_fmu_steps_a_line_of_sections_through_an_overlap_as_the_simulator_does(tmp_path):
    case = load_case(EXAMPLES / "line.toml", ["catenary.element_length=0.4", "run.dt=4e-4", "run.end=300.0"])
    built = build_fmu(case, tmp_path / "line.fmu")
    assert any(zone["name"] == "overlap 1-2" for zone in built["result"].summary["zones"])
    names = [p.name for p in case.pantographs]
    expected, _ = drive_simulator(case, names, built["steps"], built["dt"])
    forces, _ = drive_fmu(tmp_path / "line.fmu", names, built["steps"], built["dt"])
    assert np.abs(forces - expected).max() <= 1e-9 * np.abs(expected).max()


@pytest.mark.slow
def test_the_fmu_steps_the_en50318_catenary_as_the_simulator_does(tmp_path):
    case = reference_case(250.0, ["run.end=330.0", "output.histories='full'"])
    built = build_fmu(case, tmp_path / "en50318.fmu")
    names = [p.name for p in case.pantographs]
    expected, _ = drive_simulator(case, names, built["steps"], built["dt"])
    forces, _ = drive_fmu(tmp_path / "en50318.fmu", names, built["steps"], built["dt"])
    assert np.abs(forces - expected).max() <= 1e-9 * np.abs(expected).max()


@pytest.mark.slow
def test_the_fmu_steps_a_flexible_line_of_tension_sections_as_the_simulator_does(tmp_path):
    # the FMU steps both sections and all their droppers throughout; the simulator steps a section
    # (and checks its droppers) only near the train: the same forces, as nothing of a section at
    # rest or left behind reaches the pantograph
    sections = "catenary.sections=[{start = 0.0}, {start = 120.0}]"
    case = reference_case(250.0, ["catenary.n_spans=3", sections, "catenary.element_length=1.0", "run.skip_spans=1",
                                  "run.end=290.0", "output.histories='full'"])
    built = build_fmu(case, tmp_path / "flexible_line.fmu")
    assert [zone["name"] for zone in built["result"].summary["zones"]] == ["overlap 1-2"]
    names = [p.name for p in case.pantographs]
    expected, _ = drive_simulator(case, names, built["steps"], built["dt"])
    forces, _ = drive_fmu(tmp_path / "flexible_line.fmu", names, built["steps"], built["dt"])
    assert np.abs(forces - expected).max() <= 1e-9 * np.abs(expected).max()


def test_a_restored_state_steps_on_bit_for_bit_and_a_serialised_one_too(rigid):
    _, path, built = rigid
    slave, vr, _ = open_fmu(path)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    dt, out = built["dt"], [vr["leading.contact_force"], vr["trailing.head_height"]]
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=100 * dt)
    saved = slave.getFMUstate()
    serial = slave.serializeFMUstate(saved)

    def onward(start):
        values = []
        for k in range(20):
            slave.setReal([vr["leading.car_body_height"]], [1e-3 * k])
            slave.doStep(currentCommunicationPoint=start + 7 * k * dt, communicationStepSize=7 * dt)
            values.append(slave.getReal(out))
        return np.array(values)

    first = onward(100 * dt)
    slave.setFMUstate(saved)
    again = onward(100 * dt)
    slave.setFMUstate(slave.deSerializeFMUstate(serial))
    thrice = onward(100 * dt)
    assert np.array_equal(first, again) and np.array_equal(first, thrice)
    slave.freeFMUstate(saved)
    slave.terminate()
    slave.freeInstance()


HOST = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"
static void logger(fmi2ComponentEnvironment e, fmi2String i, fmi2Status s, fmi2String c, fmi2String m, ...)
{ (void)e, (void)i, (void)s, (void)c; fprintf(stderr, "%s\n", m); }
int main(int argc, char **argv) {
    void *lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate");
    fmi2EnterInitializationModeTYPE *enter =
        (fmi2EnterInitializationModeTYPE *)dlsym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *leave =
        (fmi2ExitInitializationModeTYPE *)dlsym(lib, "fmi2ExitInitializationMode");
    fmi2DoStepTYPE *step = (fmi2DoStepTYPE *)dlsym(lib, "fmi2DoStep");
    fmi2GetRealTYPE *get = (fmi2GetRealTYPE *)dlsym(lib, "fmi2GetReal");
    fmi2FreeInstanceTYPE *release = (fmi2FreeInstanceTYPE *)dlsym(lib, "fmi2FreeInstance");
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("host", fmi2CoSimulation, argv[3], argv[2], &cb, fmi2False, fmi2False);
    if (!c || enter(c) != fmi2OK || leave(c) != fmi2OK) return 3;
    double dt = atof(argv[4]);
    fmi2ValueReference vr[2] = {102, 112};
    for (int k = 0; k < 200; k++) {
        if (step(c, k * 5 * dt, 5 * dt, fmi2True) != fmi2OK) return 4;
        double f[2];
        get(c, vr, 2, f);
        printf("%.17g %.17g\n", f[0], f[1]);
    }
    release(c);
    return 0;
}
"""


def test_a_c_host_without_python_steps_the_fmu_and_its_own_sources_rebuild_it(rigid, tmp_path):
    _, path, built = rigid
    folder = extract(str(path), unzipdir=str(tmp_path / "unzipped"))
    sources = f"{folder}/sources"
    (tmp_path / "host.c").write_text(HOST)
    subprocess.run(["gcc", "-std=c99", "-O2", f"-I{sources}", "-o", str(tmp_path / "host"), str(tmp_path / "host.c"),
                    "-ldl"], check=True)
    rebuilt = tmp_path / "rebuilt.so"
    subprocess.run(["sh", f"{sources}/build.sh", str(rebuilt)], check=True)  # the FMU's own build script
    description = read_model_description(str(path))
    runs = []
    for library in (f"{folder}/binaries/linux64/pantosim_catenary.so", str(rebuilt)):
        done = subprocess.run(["env", "-i", str(tmp_path / "host"), library, f"file://{folder}/resources",
                               description.guid, repr(built["dt"])], capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        runs.append(np.array([[float(x) for x in line.split()] for line in done.stdout.splitlines()]))
    shipped, own = runs
    assert shipped.shape == (200, 2) and shipped.max() > 50.0
    assert np.array_equal(shipped, own)  # the FMU rebuilt from its sources gives the shipped binary's outputs
    slave, vr, _ = open_fmu(path)  # and the same as through fmpy
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    through = []
    for k in range(200):
        slave.doStep(currentCommunicationPoint=k * 5 * built["dt"], communicationStepSize=5 * built["dt"])
        through.append(slave.getReal([vr["leading.contact_force"], vr["trailing.contact_force"]]))
    assert np.array_equal(np.array(through), shipped)
    slave.freeInstance()


@pytest.mark.parametrize("hostile, expected", [
    ("nan height", "finite and within 5 m"),
    ("negative velocity too large", "finite and within 50 m/s"),
    ("step not a multiple of dt", "whole number of the case's dt"),
    ("past the end", "past the end of the case's run"),
    ("car body far below", None),
    ("car body beyond 5 m", "finite and within 5 m"),
])
def test_hostile_inputs_are_errors_with_a_logged_message_never_a_crash(rigid, hostile, expected):
    from fmpy.fmi1 import FMICallException

    _, path, built = rigid
    messages = []
    slave, vr, _ = open_fmu(path, messages)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    dt = built["dt"]
    if hostile == "car body far below":  # 5 m down, the limit: a finite answer, no crash (DSA380's lowest
        # spring is 0.1 N/m: the uplift holds the head up against 0.5 N less)
        before = slave.getReal([vr["leading.contact_force"]])[0]
        slave.setReal([vr["leading.car_body_height"], vr["trailing.car_body_height"]], [-5.0, -5.0])
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=2000 * dt)
        after = slave.getReal([vr["leading.contact_force"]])[0]
        assert np.isfinite(after) and 0.0 < after < before + 100.0
        slave.freeInstance()
        return
    with pytest.raises(FMICallException):
        if hostile == "nan height":
            slave.setReal([vr["leading.car_body_height"]], [float("nan")])
        elif hostile == "negative velocity too large":
            slave.setReal([vr["leading.car_body_velocity"]], [-1e3])
        elif hostile == "car body beyond 5 m":
            slave.setReal([vr["trailing.car_body_height"]], [-5.5])
        elif hostile == "step not a multiple of dt":
            slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=2.5 * dt)
        else:
            slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=built["steps"] * dt)
    assert any(expected in text for text in messages), messages
    slave.freeInstance()


def test_the_command_exports_and_refuses_what_it_cannot(tmp_path):
    from click.testing import CliRunner

    from pantosim.cli import main

    done = CliRunner().invoke(main, ["fmu", str(EXAMPLES / "paper.toml"), "-o", str(tmp_path / "a.fmu"),
                                     "--set", "catenary.n_spans=16"])
    assert done.exit_code == 0, done.output
    assert "FMI 2.0 co-simulation" in done.stdout and (tmp_path / "a.fmu").stat().st_size > 10_000
    again = CliRunner().invoke(main, ["fmu", str(EXAMPLES / "paper.toml"), "-o", str(tmp_path / "a.fmu")])
    assert again.exit_code == 2 and "exists" in again.stderr
    forced = tmp_path / "forced.toml"
    forced.write_text(VALID + '\n[[pantographs]]\nname = "load"\nmodel = "force"\noffset = -5.0\n'
                      'uplift = { static = 100.0 }\n')
    moving = CliRunner().invoke(main, ["fmu", str(forced), "-o", str(tmp_path / "b.fmu")])
    assert moving.exit_code == 2 and "pantographs.load.model" in moving.stderr and not (tmp_path / "b.fmu").exists()
    fmi3 = CliRunner().invoke(main, ["fmu", str(EXAMPLES / "paper.toml"), "-o", str(tmp_path / "c.fmu"),
                                     "--fmi", "3", "--set", "catenary.n_spans=16"])
    assert fmi3.exit_code == 0 and "FMI 3.0 co-simulation" in fmi3.stdout, fmi3.output
    assert read_model_description(str(tmp_path / "c.fmu")).fmiVersion == "3.0"
    fmi4 = CliRunner().invoke(main, ["fmu", str(EXAMPLES / "paper.toml"), "-o", str(tmp_path / "d.fmu"),
                                     "--fmi", "4"])
    assert fmi4.exit_code == 2 and "--fmi" in fmi4.stderr and not (tmp_path / "d.fmu").exists()


def test_the_fmu_opens_from_a_folder_whose_name_a_uri_escapes(rigid, tmp_path):
    _, path, _ = rigid
    spaced = tmp_path / "a folder with spaces"
    slave, vr, _ = open_fmu(path, folder=spaced)  # fmpy passes file:///.../a%20folder%20with%20spaces/resources
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    assert slave.getReal([vr["leading.contact_force"]])[0] > 50.0
    slave.freeInstance()


def test_the_external_cut_driven_by_the_internal_runs_heads_gives_its_forces(rigid, tmp_path):
    """The catenary alone, its heads prescribed at the heights the whole case's run gave them
    step by step, carries the same contact forces: the two cuts solve the same equations."""
    case, path, built = rigid
    outside = tmp_path / "catenary.fmu"
    build_fmu(case, outside, pantographs="external")
    assert validate_fmu(str(outside)) == []
    names = [p.name for p in case.pantographs]
    dt, steps = built["dt"], 600
    inner, vr, _ = open_fmu(path)
    inner.setupExperiment(startTime=0.0)
    inner.enterInitializationMode()
    inner.exitInitializationMode()
    heads = [inner.getReal([vr[f"{n}.head_height"] for n in names])]
    forces = [inner.getReal([vr[f"{n}.contact_force"] for n in names])]
    for k in range(steps):
        inner.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
        heads.append(inner.getReal([vr[f"{n}.head_height"] for n in names]))
        forces.append(inner.getReal([vr[f"{n}.contact_force"] for n in names]))
    inner.freeInstance()
    heads, forces = np.array(heads), np.array(forces)
    outer, ovr, description = open_fmu(outside)
    assert {v.name for v in description.modelVariables} >= {"leading.head_height", "leading.wire_height"}
    inputs = [ovr[f"{n}.head_height"] for n in names] + [ovr[f"{n}.head_velocity"] for n in names]
    outer.setupExperiment(startTime=0.0)
    outer.enterInitializationMode()
    outer.setReal(inputs, [*heads[0], *([0.0] * len(names))])
    outer.exitInitializationMode()
    carried = [outer.getReal([ovr[f"{n}.contact_force"] for n in names])]
    for k in range(steps):  # from the last height, at the velocity that reaches the next one
        outer.setReal(inputs, [*heads[k], *((heads[k + 1] - heads[k]) / dt)])
        outer.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
        carried.append(outer.getReal([ovr[f"{n}.contact_force"] for n in names]))
    outer.freeInstance()
    carried = np.array(carried)
    assert forces.min() > 1.0  # in contact throughout
    assert np.abs(carried - forces).max() <= 1e-9 * np.abs(forces).max()


def test_inputs_move_on_at_their_velocity_or_are_held_as_the_parameter_says(rigid):
    _, path, built = rigid
    dt, heights = built["dt"], {}
    for hold in (False, True):
        slave, vr, _ = open_fmu(path)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setBoolean([vr["hold_inputs"]], [hold])
        slave.exitInitializationMode()
        slave.setReal([vr["leading.car_body_height"], vr["leading.car_body_velocity"]], [1e-3, 0.05])
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=400 * dt)
        heights[hold] = slave.getReal([vr["leading.car_body_height"], vr["leading.contact_force"]])
        from fmpy.fmi1 import FMICallException

        with pytest.raises(FMICallException):  # fixed once initialised
            slave.setBoolean([vr["hold_inputs"]], [not hold])
        slave.freeInstance()
    assert heights[True][0] == 1e-3  # held
    assert heights[False][0] == pytest.approx(1e-3 + 0.05 * 400 * dt, rel=1e-12)  # moved on at 0.05 m/s
    assert heights[True][1] != heights[False][1]


# the train's speed as an input: uplift without an aerodynamic term, so that the car bodies'
# rest (the working height of the case's mean uplift) is the same at every speed
STILL_UPLIFT = ["pantographs.leading.uplift.aero=0", "pantographs.trailing.uplift.aero=0"]


@pytest.fixture(scope="module")
def at_160(tmp_path_factory):
    path = tmp_path_factory.mktemp("speed") / "line.fmu"
    case = load_case(EXAMPLES / "paper.toml", ["catenary.n_spans=16", "run.dt=2e-4", "run.speed_kmh=160",
                                               "run.probes=[]", *STILL_UPLIFT])
    return case, path, build_fmu(case, path)


def speed_driven(path, speed, steps, messages=None):
    """The FMU's contact forces at every step, its train driven at ``speed`` (m/s) through
    train.speed; stops early at the end of the case's run."""
    from fmpy.fmi1 import FMICallException

    slave, vr, description = open_fmu(path, messages)
    slave.setupExperiment(startTime=0.0)
    slave.setBoolean([vr["train.speed_input"]], [True])
    slave.enterInitializationMode()
    slave.setReal([vr["train.speed"]], [speed])
    slave.exitInitializationMode()
    dt = float(description.defaultExperiment.stepSize)
    forces = [vr["leading.contact_force"], vr["trailing.contact_force"]]
    rows = [slave.getReal(forces)]
    for k in range(steps - 1):
        try:
            slave.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
        except FMICallException:
            break
        rows.append(slave.getReal(forces))
    return np.array(rows).T, slave, vr


@pytest.mark.parametrize("speed_kmh", [130.0, 190.0])
def test_the_train_speed_input_runs_the_line_as_the_simulator_at_that_speed(at_160, speed_kmh):
    case, path, _ = at_160
    at_speed = load_case(EXAMPLES / "paper.toml", ["catenary.n_spans=16", "run.dt=2e-4", f"run.speed_kmh={speed_kmh}",
                                                   "run.probes=[]", *STILL_UPLIFT])
    sim = Simulator(at_speed, solver="modal")
    sim.advance()
    expected = sim.result().dataset.contact_force.values
    found, slave, vr = speed_driven(path, speed_kmh / 3.6, expected.shape[1])
    assert found.shape[1] >= expected.shape[1] - 1  # the last step may pass the case's own end
    assert slave.getReal([vr["train.speed"], vr["leading.uplift"]]) == [speed_kmh / 3.6, 90.0]
    expected = expected[:, :found.shape[1]]
    # the contact points are located on the bar's mesh as the Simulator locates them; the car
    # bodies' rest differs by 1e-7 m between the speeds' working heights: 6e-10 measured
    assert np.abs(found - expected).max() <= 1e-8 * np.abs(expected).max()
    slave.terminate()
    slave.freeInstance()


@pytest.mark.slow
def test_the_train_speed_input_runs_a_line_of_sections_through_its_overlaps(tmp_path):
    overrides = ["catenary.element_length=0.4", "run.dt=4e-4", "run.end=300.0", *STILL_UPLIFT]
    case = load_case(EXAMPLES / "line.toml", overrides)
    build_fmu(case, tmp_path / "line.fmu")
    sim = Simulator(load_case(EXAMPLES / "line.toml", [*overrides, "run.speed_kmh=130"]), solver="modal")
    sim.advance()
    expected = sim.result().dataset.contact_force.values
    found, _, _ = speed_driven(tmp_path / "line.fmu", 130.0 / 3.6, expected.shape[1])
    expected = expected[:, :found.shape[1]]
    # the irregularities (busbar joints: 0.5 m raised-cosine bumps of up to 1 mm) are sampled every
    # 2 mm along each bar at another speed than the case's, and interpolated linearly: the error
    # goes as that spacing squared, 2.1 mN measured here (it was 0.16 N with the case's 17.8 mm steps)
    assert np.abs(found - expected).max() <= 2e-5 * np.abs(expected).max()


@pytest.mark.parametrize(("what", "expected"), [
    ("speed without speed_input", "only with train.speed_input"),
    ("negative speed", "not negative"),
    ("nan speed", "not negative"),
    ("speed_input after initialisation", "fixed once initialisation is over"),
    ("past the end", "past the end of the case's run"),
])
def test_a_hostile_speed_is_an_error_with_a_logged_message(at_160, what, expected):
    from fmpy.fmi1 import FMICallException

    _, path, built = at_160
    messages = []
    slave, vr, _ = open_fmu(path, messages)
    slave.setupExperiment(startTime=0.0)
    if what not in ("speed without speed_input", "speed_input after initialisation"):
        slave.setBoolean([vr["train.speed_input"]], [True])
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    assert slave.getReal([vr["train.speed"]]) == [pytest.approx(160.0 / 3.6)]
    with pytest.raises(FMICallException):
        if what == "speed without speed_input":
            slave.setReal([vr["train.speed"]], [30.0])
        elif what == "negative speed":
            slave.setReal([vr["train.speed"]], [-1.0])
        elif what == "nan speed":
            slave.setReal([vr["train.speed"]], [float("nan")])
        elif what == "speed_input after initialisation":
            slave.setBoolean([vr["train.speed_input"]], [True])
        else:  # twice the case's speed for as long as the case's run takes
            slave.setReal([vr["train.speed"]], [2 * 160.0 / 3.6])
            slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=built["steps"] * built["dt"])
    assert any(expected in text for text in messages), messages
    slave.freeInstance()
