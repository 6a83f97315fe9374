#!/usr/bin/env python3
"""Build and run a DPMFoam case of the paper box (launch/scenes/paper/box30_v16.2.toml),
then compute the cloud metrics of dem-node's metrics.csv from its particles.

Usage: dpmfoam_box30.py POURED_TOML CASE_DIR [--end 0.8]

The case, as close to the scene as DPMFoam (OpenFOAM v1912) allows:
- tank 0.18 x 0.18 x 0.30 m, 24 x 24 x 40 cells (the scene's 7.5 mm), water
  (rho 998.2 kg/m3, nu 1.0034e-6 m2/s); no-slip walls and floor, slip lid (the scene's z+);
- the scene's poured fill (OUT/poured.toml of a `plunge run`, the same 638 positions);
- glass beads d = 3 mm, rho 2420 kg/m3, E = 1e7 Pa, nu = 0.25, friction 0.3, restitution 0.9:
  DPMFoam's pairSpringSliderDashpot is the Hertz spring with the delta^1/4 dashpot of the
  paper (eq. 25; alpha below from e = 0.9), Mindlin-like tangential spring, Coulomb slider;
  it has no twisting spring or dashpot (the scene has Marshall's);
- forces: ErgunWenYuDrag (Ergun below eps = 0.8, Wen-Yu above; the scene runs standard_ergun),
  pressureGradient, virtualMass (C_m = 0.5), gravity; eps from the cell of each centre
  (DPMFoam has no kernel; the scene spreads with sigma = 3 mm);
- fluid step 1.0239e-3 s (the scene's coupling interval), collisions sub-cycled at 10 steps
  per contact (the paper's dt = t_c / 10).
"""
import math
import os
import re
import subprocess
import sys
import time
import tomllib

RHO_F, NU_F = 998.2, 1.0034e-6
RHO_P, E_P, POISSON, MU, E_REST, D = 2420.0, 1e7, 0.25, 0.3, 0.9, 3e-3
L, H = 0.18, 0.30
N = (24, 24, 40)
DT = 1.0239e-3
SURFACE = 0.30  # reference_z of the scene: depths from the water surface


def alpha_for_restitution(e):
    """alpha of the dashpot  alpha sqrt(m k) delta^1/4 v  giving restitution e for the Hertz
    spring (dimensionless u'' = -(u^1.5 + alpha u^0.25 u'), force clamped at zero: the same
    bisection as dem-node's contact::damping::alpha_prime)."""

    def restitution(a):
        h = 2e-4
        u, w = 0.0, 1.0

        def acc(u, w):
            up = max(u, 0.0)
            return -max(up * math.sqrt(up) + a * up ** 0.25 * w, 0.0)

        while True:
            k1u, k1w = w, acc(u, w)
            k2u, k2w = w + 0.5 * h * k1w, acc(u + 0.5 * h * k1u, w + 0.5 * h * k1w)
            k3u, k3w = w + 0.5 * h * k2w, acc(u + 0.5 * h * k2u, w + 0.5 * h * k2w)
            k4u, k4w = w + h * k3w, acc(u + h * k3u, w + h * k3w)
            un = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u)
            wn = w + h / 6 * (k1w + 2 * k2w + 2 * k3w + k4w)
            if un <= 0:
                s = u / (u - un)
                return -(w + s * (wn - w))
            if wn < 0 and acc(un, wn) == 0:
                return -wn
            u, w = un, wn

    lo, hi = 0.0, 1.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if restitution(mid) > e:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


HEADER = """FoamFile
{{
    version     2.0;
    format      ascii;
    class       {cls};
    location    "{loc}";
    object      {obj};
}}
"""


def write(case, rel, cls, body):
    path = os.path.join(case, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    loc, obj = os.path.split(rel)
    with open(path, "w") as f:
        f.write(HEADER.format(cls=cls, loc=loc, obj=obj) + body)


def write_every(end):
    """Fluid steps between writes: the divisor of the run's step count nearest 0.1 s, so
    that the last step is written too (781 = 11 x 71 for the scene's 0.8 s)."""
    steps = round(end / DT)
    return min((k for k in range(1, steps + 1) if steps % k == 0), key=lambda k: abs(k * DT - 0.1))


def build(case, positions, end):
    alpha = alpha_for_restitution(E_REST)
    write(case, "system/blockMeshDict", "dictionary", f"""
scale 1;
vertices ( (0 0 0) ({L} 0 0) ({L} {L} 0) (0 {L} 0) (0 0 {H}) ({L} 0 {H}) ({L} {L} {H}) (0 {L} {H}) );
blocks ( hex (0 1 2 3 4 5 6 7) ({N[0]} {N[1]} {N[2]}) simpleGrading (1 1 1) );
boundary
(
    walls {{ type wall; faces ( (0 4 7 3) (1 2 6 5) (0 1 5 4) (3 7 6 2) (0 3 2 1) ); }}
    lid {{ type wall; faces ( (4 5 6 7) ); }}
);
""")
    write(case, "system/controlDict", "dictionary", f"""
application DPMFoam;
startFrom startTime; startTime 0; stopAt endTime; endTime {round(end / DT) * DT};
deltaT {DT};
writeControl timeStep; writeInterval {write_every(end)};
purgeWrite 0; writeFormat ascii; writePrecision 10; writeCompression off;
timeFormat general; timePrecision 8; runTimeModifiable no;
InfoSwitches {{ writeLagrangianPositions 1; }}
""")
    write(case, "system/fvSchemes", "dictionary", """
ddtSchemes { default Euler; }
gradSchemes { default Gauss linear; }
divSchemes
{
    default none;
    div(alphaPhi.water,U.water) Gauss linear;
    div(((alpha.water*nuEff.water)*dev2(T(grad(U.water))))) Gauss linear;
}
laplacianSchemes { default Gauss linear corrected; }
interpolationSchemes { default linear; }
snGradSchemes { default corrected; }
""")
    write(case, "system/fvSolution", "dictionary", """
solvers
{
    "(p|kinematicCloud:theta)" { solver GAMG; tolerance 1e-9; relTol 0.01; smoother GaussSeidel; }
    "(p|kinematicCloud:theta)Final" { solver GAMG; tolerance 1e-9; relTol 0; smoother GaussSeidel; }
    "(U.water)" { solver smoothSolver; smoother symGaussSeidel; tolerance 1e-9; relTol 0.1; }
    "(U.water)Final" { solver smoothSolver; smoother symGaussSeidel; tolerance 1e-9; relTol 0; }
}
PIMPLE { nOuterCorrectors 1; nCorrectors 2; momentumPredictor yes; nNonOrthogonalCorrectors 0; pRefCell 0; pRefValue 0; }
relaxationFactors {}
""")
    write(case, "constant/g", "uniformDimensionedVectorField", """
dimensions [0 1 -2 0 0 0 0];
value (0 0 -9.81);
""")
    write(case, "constant/transportProperties", "dictionary", f"""
continuousPhase water;
rho.water {RHO_F};
transportModel Newtonian;
nu {NU_F};
""")
    write(case, "constant/turbulenceProperties.water", "dictionary", "simulationType laminar;\n")
    write(case, "0/U.water", "volVectorField", """
dimensions [0 1 -1 0 0 0 0];
internalField uniform (0 0 0);
boundaryField { walls { type noSlip; } lid { type slip; } }
""")
    write(case, "0/p", "volScalarField", """
dimensions [0 2 -2 0 0 0 0];
internalField uniform 0;
boundaryField
{
    walls { type fixedFluxPressure; value $internalField; }
    lid { type fixedFluxPressure; value $internalField; }
}
""")
    pos = "\n".join(f"({x:.12g} {y:.12g} {z:.12g})" for x, y, z in positions)
    write(case, "constant/kinematicCloudPositions", "vectorField", f"\n{len(positions)}\n(\n{pos}\n)\n")
    wall = f"""{{ type rebound; e {E_REST}; mu {MU}; }}"""
    write(case, "constant/kinematicCloudProperties", "dictionary", f"""
solution
{{
    active true; coupled true; transient yes; cellValueSourceCorrection off;
    interpolationSchemes {{ rho.water cell; U.water cellPoint; mu.water cell; DUcDt cell; }}
    integrationSchemes {{ U Euler; }}
    sourceTerms {{ schemes {{ U semiImplicit 1; }} }}
}}
constantProperties
{{
    parcelTypeId 1; rhoMin 1e-15; minParcelMass 1e-15;
    rho0 {RHO_P}; youngsModulus {E_P}; poissonsRatio {POISSON};
    constantVolume false; alphaMax 0.99;
}}
subModels
{{
    particleForces
    {{
        ErgunWenYuDrag {{ alphac alpha.water; }}
        pressureGradient {{ U U.water; }}
        virtualMass {{ Cvm 0.5; }}
        gravity;
    }}
    injectionModels
    {{
        fill
        {{
            type manualInjection; massTotal 0; parcelBasisType fixed; nParticle 1; SOI 0;
            positionsFile "kinematicCloudPositions"; U0 (0 0 0);
            sizeDistribution {{ type fixedValue; fixedValueDistribution {{ value {D}; }} }}
        }}
    }}
    dispersionModel none;
    patchInteractionModel localInteraction;
    localInteractionCoeffs {{ patches ( walls {wall} lid {wall} ); }}
    heatTransferModel none;
    surfaceFilmModel none;
    collisionModel pairCollision;
    pairCollisionCoeffs
    {{
        maxInteractionDistance {D};
        writeReferredParticleCloud no;
        pairModel pairSpringSliderDashpot;
        pairSpringSliderDashpotCoeffs
        {{
            useEquivalentSize no; alpha {alpha:.6f}; b 1.5; mu {MU};
            cohesionEnergyDensity 0; collisionResolutionSteps 10;
        }};
        wallModel wallSpringSliderDashpot;
        wallSpringSliderDashpotCoeffs
        {{
            useEquivalentSize no; collisionResolutionSteps 10;
            youngsModulus {E_P}; poissonsRatio {POISSON}; alpha {alpha:.6f}; b 1.5; mu {MU};
            cohesionEnergyDensity 0;
        }};
        U U.water;
    }}
    stochasticCollisionModel none;
    radiation off;
}}
cloudFunctions {{}}
""")
    return alpha


def read_vectors(path):
    txt = open(path).read()
    return [tuple(float(v) for v in m.groups()) for m in re.finditer(r"\(([-+0-9.eE]+) ([-+0-9.eE]+) ([-+0-9.eE]+)\)", txt)]


def metrics(case):
    """Per written time: the metrics.csv columns front_depth, centroid_depth, settling_speed,
    spread_x (dem-node/src/metrics.rs: the 1st percentile of z, the mean, -mean v_z, the
    1-99 percentile extent in x)."""
    rows = []
    for t in sorted((d for d in os.listdir(case) if re.fullmatch(r"[0-9.e-]+", d) and d != "0"), key=float):
        cloud = os.path.join(case, t, "lagrangian", "kinematicCloud")
        if not os.path.isdir(cloud):
            continue
        x = read_vectors(os.path.join(cloud, "positions"))
        u = read_vectors(os.path.join(cloud, "U"))
        n = len(x)
        zs = sorted(p[2] for p in x)
        xs = sorted(p[0] for p in x)
        k = round(0.01 * (n - 1))
        hi = round(0.99 * (n - 1))
        rows.append({
            "t": float(t), "n": n,
            "front_depth": SURFACE - zs[k],
            "centroid_depth": SURFACE - sum(zs) / n,
            "settling_speed": -sum(v[2] for v in u) / n,
            "spread_x": xs[hi] - xs[k],
        })
    return rows


def main():
    poured, case = sys.argv[1], sys.argv[2]
    end = float(sys.argv[sys.argv.index("--end") + 1]) if "--end" in sys.argv else 0.8
    fill = tomllib.load(open(poured, "rb"))
    positions = [tuple(p) for s in fill["sets"] for p in s["x"]]
    alpha = build(case, positions, end)
    print(f"dpmfoam case: {len(positions)} beads, alpha {alpha:.4f} for e = {E_REST}", flush=True)
    subprocess.run(["blockMesh"], cwd=case, check=True, stdout=open(os.path.join(case, "log.blockMesh"), "w"))
    t0 = time.time()
    subprocess.run(["DPMFoam"], cwd=case, check=True, stdout=open(os.path.join(case, "log.DPMFoam"), "w"), stderr=subprocess.STDOUT)
    wall = time.time() - t0
    print(f"dpmfoam wall: {wall:.1f} s for {end} s simulated")
    print("t,n,front_depth,centroid_depth,settling_speed,spread_x")
    for r in metrics(case):
        print(f"{r['t']:.4f},{r['n']},{r['front_depth']:.5f},{r['centroid_depth']:.5f},{r['settling_speed']:.5f},{r['spread_x']:.5f}")


if __name__ == "__main__":
    main()
