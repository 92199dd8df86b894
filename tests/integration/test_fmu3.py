"""The case as an FMI 3.0 co-simulation FMU (``--fmi 3``): it validates, ships fmu3.c over the
same model and core as FMI 2.0, gives the FMI 2.0 FMU's outputs to the bit with the car bodies
or heads driven, saves, restores and serialises its state, runs in a C host with no Python in
its process, and refuses hostile inputs with a logged message."""

import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from conftest import EXAMPLES, beside

from pantosim import load_case

fmpy = pytest.importorskip("fmpy")
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="building an FMU needs gcc")

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from pantosim.cosim.fmu import build_fmu  # noqa: E402

EVERY = 5  # communication step in dt
CUTS = {"internal": ("car_body_height", "car_body_velocity", "head_height"),
        "external": ("head_height", "head_velocity", "wire_height")}


@pytest.fixture(scope="module", params=sorted(CUTS))
def both(request, tmp_path_factory):
    """An FMI 2 and an FMI 3 FMU of one small rigid case and cut."""
    case = load_case(EXAMPLES / "paper.toml", ["catenary.n_spans=12", "run.dt=2e-4", "run.speed_kmh=160",
                                               "run.probes=[]", "run.skip_spans=2"])
    folder = tmp_path_factory.mktemp("fmu3")
    built = {v: build_fmu(case, folder / f"line{v}.fmu", pantographs=request.param, fmi=v) for v in "23"}
    return request.param, folder / "line2.fmu", folder / "line3.fmu", built["3"], case


def open_3(path, messages=None):
    description = read_model_description(str(path))
    slave = FMU3Slave(guid=description.guid, unzipDirectory=extract(str(path), unzipdir=str(beside(path))),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="line")
    if messages is None:
        slave.instantiate()
    else:
        slave.instantiate(loggingOn=True, logMessage=lambda env, status, category, text: messages.append(text.decode()))
    return slave, {v.name: v.valueReference for v in description.modelVariables}


def motion(point, dt, cut):
    """The input at a communication point: a car body's heave, or a head held near the wire."""
    t = point * dt
    base = 0.0 if cut == "internal" else 0.004
    return base + 2e-3 * np.sin(2 * np.pi * 1.5 * t), 2e-3 * 2 * np.pi * 1.5 * np.cos(2 * np.pi * 1.5 * t)


def drive(slave, set_, get, vr, names, cut, dt, points):
    height, velocity, shown = CUTS[cut]
    inputs = [vr[f"{n}.{height}"] for n in names] + [vr[f"{n}.{velocity}"] for n in names]
    outputs = [vr[f"{n}.{kind}"] for n in names for kind in ("contact_force", shown, "contact_x")]
    rows = []
    for k in range(points):
        z, v = motion(k * EVERY, dt, cut)
        set_(inputs, [z] * len(names) + [v] * len(names))
        if k == 0:
            slave.exitInitializationMode()
        slave.doStep(currentCommunicationPoint=k * EVERY * dt, communicationStepSize=EVERY * dt)
        rows.append(get(outputs))
    return np.array(rows)


def test_an_fmi3_fmu_validates_and_ships_its_sources_and_binary(both):
    cut, _, path, built, case = both
    assert validate_fmu(str(path)) == []
    names = set(zipfile.ZipFile(path).namelist())
    assert {"modelDescription.xml", "binaries/x86_64-linux/pantosim_catenary.so", "resources/model.bin",
            "sources/core.c", "sources/model.c", "sources/fmu3.c", "sources/build.sh",
            "sources/fmi3Functions.h"} <= names
    assert "sources/fmu2.c" not in names
    description = read_model_description(str(path))
    assert description.fmiVersion == "3.0" and description.guid == built["guid"]
    cosim = description.coSimulation  # fmpy reads FMI 3's canGetAndSetFMUState into FMI 2's name
    assert cosim.canGetAndSetFMUstate and cosim.canSerializeFMUstate
    variables = {v.name: v for v in description.modelVariables}
    assert variables["leading.contact_force"].unit == "N" and variables["leading.contact_force"].type == "Float64"
    assert variables["time"].causality == "independent"
    assert variables[f"trailing.{CUTS[cut][0]}"].causality == "input"
    unzipped = extract(str(path), unzipdir=str(beside(path)))
    libraries = subprocess.run(["ldd", f"{unzipped}/binaries/x86_64-linux/pantosim_catenary.so"],
                               capture_output=True, text=True).stdout
    assert {line.split()[0] for line in libraries.splitlines() if "=>" in line} <= {"libm.so.6", "libc.so.6"}


def test_an_fmi3_fmu_gives_the_fmi2_fmus_outputs_to_the_bit(both):
    cut, path2, path3, built, case = both
    names = [p.name for p in case.pantographs]
    dt, points = built["dt"], (built["steps"] - 1) // EVERY
    description = read_model_description(str(path2))
    two = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path2), unzipdir=str(beside(path2))),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="two")
    two.instantiate()
    two.setupExperiment(startTime=0.0)
    two.enterInitializationMode()
    vr2 = {v.name: v.valueReference for v in description.modelVariables}
    expected = drive(two, two.setReal, two.getReal, vr2, names, cut, dt, points)
    three, vr3 = open_3(path3)
    three.enterInitializationMode(startTime=0.0)
    found = drive(three, three.setFloat64, three.getFloat64, vr3, names, cut, dt, points)
    assert found.shape == (points, 3 * len(names)) and np.abs(found[:, 0]).max() > 50.0
    assert np.array_equal(found, expected)
    for slave in (two, three):
        slave.terminate()
        slave.freeInstance()


def test_an_fmi3_state_restored_or_deserialised_continues_bit_for_bit(both):
    cut, _, path, built, case = both
    slave, vr = open_3(path)
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    dt, outputs = built["dt"], [vr[f"{p.name}.contact_force"] for p in case.pantographs]
    t = 0.0
    for _ in range(40):
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=EVERY * dt)
        t += EVERY * dt
    saved, start = slave.getFMUState(), t

    def onward():
        rows, now = [], start
        for _ in range(30):
            slave.doStep(currentCommunicationPoint=now, communicationStepSize=EVERY * dt)
            now += EVERY * dt
            rows.append(slave.getFloat64(outputs))
        return np.array(rows)

    first = onward()
    slave.setFMUState(saved)
    again = onward()
    slave.setFMUState(slave.deserializeFMUState(slave.serializeFMUState(saved)))
    thrice = onward()
    assert np.abs(first).max() > 10.0
    assert np.array_equal(first, again) and np.array_equal(first, thrice)
    slave.freeFMUState(saved)
    slave.terminate()
    slave.freeInstance()


@pytest.mark.parametrize(("value", "message"), [(float("nan"), "within 5 m"), (7.0, "within 5 m")])
def test_hostile_fmi3_inputs_are_errors_with_a_logged_message(both, value, message):
    from fmpy.fmi1 import FMICallException

    cut, _, path, _, case = both
    messages = []
    slave, vr = open_3(path, messages)
    slave.enterInitializationMode(startTime=0.0)
    with pytest.raises(FMICallException):
        slave.setFloat64([vr[f"leading.{CUTS[cut][0]}"]], [value])
    assert any(message in text for text in messages), messages
    with pytest.raises(FMICallException):  # a step the case's dt does not divide
        slave.exitInitializationMode()
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1.5e-4)
    assert any("whole number of the case's dt" in text for text in messages), messages
    slave.freeInstance()


HOST = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi3Functions.h"
static void logger(fmi3InstanceEnvironment e, fmi3Status s, fmi3String c, fmi3String m)
{ (void)e, (void)s, (void)c; fprintf(stderr, "%s\n", m); }
int main(int argc, char **argv) {
    (void)argc;
    void *lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    fmi3InstantiateCoSimulationTYPE *instantiate =
        (fmi3InstantiateCoSimulationTYPE *)dlsym(lib, "fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *enter =
        (fmi3EnterInitializationModeTYPE *)dlsym(lib, "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *leave =
        (fmi3ExitInitializationModeTYPE *)dlsym(lib, "fmi3ExitInitializationMode");
    fmi3DoStepTYPE *step = (fmi3DoStepTYPE *)dlsym(lib, "fmi3DoStep");
    fmi3GetFloat64TYPE *get = (fmi3GetFloat64TYPE *)dlsym(lib, "fmi3GetFloat64");
    fmi3FreeInstanceTYPE *release = (fmi3FreeInstanceTYPE *)dlsym(lib, "fmi3FreeInstance");
    fmi3Instance c = instantiate("host", argv[3], argv[2], fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL,
                                 logger, NULL);
    if (!c || enter(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) != fmi3OK || leave(c) != fmi3OK) return 3;
    double dt = atof(argv[4]);
    fmi3ValueReference vr[2] = {102, 112};
    for (int k = 0; k < 200; k++) {
        fmi3Boolean event, stop, early;
        fmi3Float64 last;
        if (step(c, k * 5 * dt, 5 * dt, fmi3True, &event, &stop, &early, &last) != fmi3OK) return 4;
        double f[2];
        get(c, vr, 2, f, 2);
        printf("%.17g %.17g\n", f[0], f[1]);
    }
    release(c);
    return 0;
}
"""


def test_a_c_host_without_python_steps_the_fmi3_fmu(both, tmp_path):
    cut, _, path, built, _ = both
    folder = extract(str(path), unzipdir=str(tmp_path / "unzipped"))
    (tmp_path / "host.c").write_text(HOST)
    subprocess.run(["gcc", "-std=c99", "-O2", f"-I{folder}/sources", "-o", str(tmp_path / "host"),
                    str(tmp_path / "host.c"), "-ldl"], check=True)
    done = subprocess.run(["env", "-i", str(tmp_path / "host"), f"{folder}/binaries/x86_64-linux/pantosim_catenary.so",
                           f"{folder}/resources/", built["guid"], repr(built["dt"])], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    forces = np.array([[float(x) for x in line.split()] for line in done.stdout.splitlines()])
    slave, vr = open_3(path)
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    through = []
    for k in range(200):
        slave.doStep(currentCommunicationPoint=k * 5 * built["dt"], communicationStepSize=5 * built["dt"])
        through.append(slave.getFloat64([vr["leading.contact_force"], vr["trailing.contact_force"]]))
    assert forces.shape == (200, 2) and forces.max() > 50.0
    assert np.array_equal(forces, np.array(through))
