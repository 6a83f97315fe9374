"""What the FMU checks share: one line per check, the tally, and the 75 function names of
FMI 3.0 (FMI 3.0.1 §2.5) every FMU must export."""
import sys

results = []


def check(name, ok, detail=""):
    results.append(ok)
    print(f"{'ok  ' if ok else 'FAIL'} {name}" + (f": {detail}" if detail else ""))


def run_check(name, fn):
    try:
        ok, detail = fn()
    except Exception as e:  # a check that raises has failed, with the reason shown
        ok, detail = False, f"{type(e).__name__}: {e}"
    check(name, ok, detail)


FMI3_FUNCTIONS = """GetVersion SetDebugLogging InstantiateModelExchange InstantiateCoSimulation
InstantiateScheduledExecution FreeInstance EnterInitializationMode ExitInitializationMode
EnterEventMode Terminate Reset GetFloat32 GetFloat64 GetInt8 GetUInt8 GetInt16 GetUInt16
GetInt32 GetUInt32 GetInt64 GetUInt64 GetBoolean GetString GetBinary GetClock SetFloat32
SetFloat64 SetInt8 SetUInt8 SetInt16 SetUInt16 SetInt32 SetUInt32 SetInt64 SetUInt64
SetBoolean SetString SetBinary SetClock GetNumberOfVariableDependencies
GetVariableDependencies GetFMUState SetFMUState FreeFMUState SerializedFMUStateSize
SerializeFMUState DeserializeFMUState GetDirectionalDerivative GetAdjointDerivative
EnterConfigurationMode ExitConfigurationMode GetIntervalDecimal GetIntervalFraction
GetShiftDecimal GetShiftFraction SetIntervalDecimal SetIntervalFraction SetShiftDecimal
SetShiftFraction EvaluateDiscreteStates UpdateDiscreteStates EnterContinuousTimeMode
CompletedIntegratorStep SetTime SetContinuousStates GetContinuousStateDerivatives
GetEventIndicators GetContinuousStates GetNominalsOfContinuousStates
GetNumberOfEventIndicators GetNumberOfContinuousStates EnterStepMode GetOutputDerivatives
DoStep ActivateModelPartition""".split()



def exported_functions(so_path):
    """The FMI 3.0 functions missing from the shared object at `so_path`."""
    import ctypes
    lib = ctypes.CDLL(str(so_path))
    return [f for f in FMI3_FUNCTIONS if not hasattr(lib, "fmi3" + f)]


def tally(name):
    """Print the tally and exit 1 when any check failed."""
    passed = sum(results)
    print(f"{name}: {passed} passed, {len(results) - passed} failed")
    sys.exit(0 if passed == len(results) else 1)
