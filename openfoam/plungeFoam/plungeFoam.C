/*---------------------------------------------------------------------------*\
Application
    plungeFoam

Description
    An OpenFOAM fluid participant of a Plunge run (docs/openfoam.md). It takes the fluid
    role of the Plunge link (link-c, docs/protocol.md) against `dem-node couple` and solves
    the volume-averaged incompressible equations as DPMFoam's continuous phase does
    (applications/solvers/lagrangian/DPMFoam of OpenFOAM v1912: UcEqn.H and pEqn.H), with
    the particle cloud replaced by the DEM node's frames:

        d(alpha)/dt + div(alpha U) = 0
        alpha dU/dt + div(alphaPhi U) - U div(alphaPhi)
            - laplacian(alpha nu, U) - div(alpha nu dev2(T(grad U)))
          = - alpha grad p + S/rho - K U/rho

    with alpha the void fraction of the DEM frame (cells), d(alpha)/dt its
    void_fraction_rate, S its momentum_source (N/m3 on the MAC faces, entering the face
    fluxes as DPMFoam's phicForces do) and K its drag_coefficient when the DEM node sends
    the semi-implicit exchange (a cell value, the mean over the cell's interior faces, taken
    implicitly as DPMFoam's cloud Sp). p is the kinematic pressure departure p'/rho, and
    it acts as -alpha grad p: the "set II" form (CFDEMcoupling's model A, Zhou et al.
    2010) that the DEM node's force -V grad p' on the particles assumes. DPMFoam itself
    writes -grad p, which with that particle force would count the pressure on the
    solid volume twice (docs/openfoam.md).
    The time derivative is written alpha dU/dt (DPMFoam: ddt(alpha, U) - U ddt(alpha)),
    equal to it with continuity, so the DEM's rate is the only time change of alpha.

    Every coupling interval is advanced in equal sub-steps within constant/plungeDict's
    maxCo, and the face velocities go back as the face fluxes over the face areas: on the
    blockMesh hex grid equal to the Plunge grid this is the MAC face velocity. The
    pressure gradient on the faces goes too, for the particles' -V grad p' force.

Usage
    plungeFoam -listen ENDPOINT|-connect ENDPOINT -runId ID
    (the run key from PLUNGE_RUN_KEY, as for every Plunge participant)
\*---------------------------------------------------------------------------*/

#include "fvCFD.H"
#include "pimpleControl.H"
#include "constrainHbyA.H"
#include "constrainPressure.H"
#include "plungeGridMap.H"
#include "plunge_link.h"

#include <chrono>
#include <cstdlib>
#include <iostream>
#include <cmath>
#include <vector>

using namespace Foam;

namespace
{

int linkFailure(const char* what, PlungeStatus s)
{
    std::cerr << "plungeFoam: " << what << ": status " << int(s) << ": "
        << plunge_last_error() << std::endl;
    return 1;
}

//- End the process with `code` (docs/protocol.md: 3 refused at the handshake, 1 another
//  failure). Returning it from main is not enough: the exit status of an OpenFOAM
//  application that returns non-zero after its link closed was measured 0 (the
//  conformance suite's refusal cases), so the status is given to _Exit, after the logs.
[[noreturn]] void exitWith(int code)
{
    std::cout.flush();
    std::cerr.flush();
    std::_Exit(code);
}

//- A face array of the frame (one value per Plunge face normal to `a`), or nullptr.
const double* faceArray
(
    const PlungeFrame* frame,
    const char* name,
    const plungeGridMap& map,
    label a
)
{
    uintptr_t n = 0;
    const double* v = plunge_frame_get(frame, name, &n);
    if (v && label(n) != map.nFaces(a))
    {
        FatalErrorInFunction << "field " << name << " has " << label(n)
            << " values, the grid " << map.nFaces(a) << exit(FatalError);
    }
    return v;
}

} // namespace

int main(int argc, char *argv[])
{
    argList::addNote
    (
        "The fluid participant of a Plunge run: DPMFoam's continuous phase with the"
        " void fraction and momentum source of a Plunge DEM node (docs/openfoam.md)."
    );
    argList::addOption("listen", "endpoint", "Zenoh locator to listen on");
    argList::addOption("connect", "endpoint", "Zenoh locator of the DEM node");
    argList::addOption("runId", "id", "the run id both participants share");
    argList::noParallel();

    #include "setRootCase.H"
    #include "createTime.H"
    #include "createMesh.H"

    pimpleControl pimple(mesh);

    #include "createFields.H"

    // The grid this case is, and the map between its cells and faces and Plunge's.
    PlungeGrid grid;
    label n[3];
    scalar o[3], h[3];
    {
        const labelList cells(plungeDict.get<labelList>("cells"));
        if (cells.size() != 3)
        {
            FatalIOErrorInFunction(plungeDict) << "`cells` needs 3 counts"
                << exit(FatalIOError);
        }
        const vector origin(plungeDict.get<vector>("origin"));
        const vector spacing(plungeDict.get<vector>("spacing"));
        for (label a = 0; a < 3; a++)
        {
            n[a] = cells[a]; o[a] = origin[a]; h[a] = spacing[a];
            grid.cells[a] = uint32_t(n[a]);
            grid.origin[a] = o[a];
            grid.spacing[a] = h[a];
        }
    }
    const plungeGridMap map(mesh, n, o, h);
    const wordList boundaryKinds(plungeDict.get<wordList>("boundaries"));
    if (boundaryKinds.size() != 6)
    {
        FatalIOErrorInFunction(plungeDict) << "`boundaries` needs 6 kinds (x- x+ y- y+ z- z+)"
            << exit(FatalIOError);
    }
    const char* kinds[6];
    forAll(boundaryKinds, i) kinds[i] = boundaryKinds[i].c_str();
    const scalar maxCo = plungeDict.getOrDefault<scalar>("maxCo", 0.5);
    const label maxSubsteps = plungeDict.getOrDefault<label>("maxSubsteps", 2000);

    if (args.found("listen") == args.found("connect"))
    {
        FatalErrorInFunction << "give exactly one of -listen ENDPOINT and -connect ENDPOINT"
            << exit(FatalError);
    }
    if (!args.found("runId"))
    {
        FatalErrorInFunction << "-runId ID is required" << exit(FatalError);
    }
    const std::string endpoint = args.found("listen") ? args["listen"] : args["connect"];
    const std::string runId = args["runId"];

    PlungeOptions opt = {};
    opt.role = PLUNGE_ROLE_FLUID;
    opt.run_id = runId.c_str();
    if (args.found("listen")) opt.listen = endpoint.c_str();
    else opt.connect = endpoint.c_str();
    opt.peer_timeout_s = plungeDict.getOrDefault<scalar>("peerTimeout", 30);

    PlungeLink* link = nullptr;
    PlungeStatus s = plunge_link_open(&opt, &link);
    if (s != PLUNGE_STATUS_OK) exitWith(linkFailure("open", s));
    PlungeRunInfo run;
    s = plunge_link_handshake_fluid
    (
        link, &grid, kinds, rho.value(), nu.value(), 0, &run
    );
    if (s != PLUNGE_STATUS_OK)
    {
        linkFailure("handshake", s);
        plunge_link_close(link);
        exitWith(3);  // docs/protocol.md: refused at the handshake
    }
    Info<< "plungeFoam: " << plunge_version() << ", run " << runId << ": "
        << label(run.steps) << " coupling steps of " << run.interval << " s, "
        << (run.parallel ? "parallel" : "serial") << " scheme" << nl << endl;
    runTime.setEndTime(run.interval*scalar(run.steps + 1));

    const char* velocityNames[3] = {"velocity_x", "velocity_y", "velocity_z"};
    const char* gradientNames[3] =
        {"pressure_gradient_x", "pressure_gradient_y", "pressure_gradient_z"};
    const char* sourceNames[3] =
        {"momentum_source_x", "momentum_source_y", "momentum_source_z"};
    const char* coefficientNames[3] =
        {"drag_coefficient_x", "drag_coefficient_y", "drag_coefficient_z"};
    std::vector<double> faceOut[3], gradOut[3];
    for (label a = 0; a < 3; a++)
    {
        faceOut[a].assign(map.nFaces(a), 0.0);
        gradOut[a].assign(map.nFaces(a), 0.0);
    }

    // The face velocities (m/s, +axis) and pressure gradients (Pa/m) of the state now.
    auto fluidFrame = [&](uint64_t step, double time) -> PlungeFrame*
    {
        const surfaceScalarField snGradp(fvc::snGrad(p));
        const surfaceScalarField& magSf = mesh.magSf();
        for (label f = 0; f < mesh.nInternalFaces(); f++)
        {
            const label a = map.faceAxis_[f], i = map.faceIndex_[f];
            faceOut[a][i] = phi[f]/magSf[f]*map.faceSign_[f];
            gradOut[a][i] = rho.value()*snGradp[f]*map.faceSign_[f];
        }
        forAll(mesh.boundary(), pi)
        {
            const fvsPatchScalarField& pphi = phi.boundaryField()[pi];
            const fvsPatchScalarField& pmag = magSf.boundaryField()[pi];
            // Walls, slip and inflow faces carry no pressure gradient to the particles
            // (fluid-node/src/solver.rs pressure_gradient); outflow faces (p fixed) do.
            const bool fixedP = p.boundaryField()[pi].fixesValue();
            forAll(pphi, j)
            {
                const label a = map.patchAxis_[pi][j], i = map.patchIndex_[pi][j];
                const scalar sgn = map.patchSign_[pi][j];
                faceOut[a][i] = pphi[j]/pmag[j]*sgn;
                gradOut[a][i] =
                    fixedP ? rho.value()*snGradp.boundaryField()[pi][j]*sgn : 0.0;
            }
        }
        PlungeFrame* out = plunge_frame_new(step, time, run.interval);
        for (label a = 0; a < 3; a++)
        {
            plunge_frame_set(out, velocityNames[a], faceOut[a].data(), faceOut[a].size());
            plunge_frame_set(out, gradientNames[a], gradOut[a].data(), gradOut[a].size());
        }
        return out;
    };

    // Load the DEM frame: alpha and its rate on the cells, the momentum source into the
    // face force flux (S/rho . Sf), the drag coefficient (if sent) as a cell value.
    bool implicitDrag = false;
    auto loadDemFrame = [&](const PlungeFrame* in)
    {
        uintptr_t nc = 0, nr = 0;
        const double* eps = plunge_frame_get(in, "void_fraction", &nc);
        const double* rate = plunge_frame_get(in, "void_fraction_rate", &nr);
        if (!eps || label(nc) != map.nCells() || (rate && label(nr) != map.nCells()))
        {
            FatalErrorInFunction << "the DEM frame has no void fraction of the grid's "
                << map.nCells() << " cells" << exit(FatalError);
        }
        forAll(alpha, c)
        {
            alpha[c] = eps[map.cell_[c]];
            dAlphadt[c] = rate ? rate[map.cell_[c]] : 0.0;
        }
        alpha.correctBoundaryConditions();
        const double* S[3];
        const double* K[3];
        implicitDrag = true;
        for (label a = 0; a < 3; a++)
        {
            S[a] = faceArray(in, sourceNames[a], map, a);
            K[a] = faceArray(in, coefficientNames[a], map, a);
            if (!S[a])
            {
                FatalErrorInFunction << "the DEM frame has no " << sourceNames[a]
                    << exit(FatalError);
            }
            implicitDrag = implicitDrag && K[a];
        }
        const surfaceVectorField& Sf = mesh.Sf();
        for (label f = 0; f < mesh.nInternalFaces(); f++)
        {
            const label a = map.faceAxis_[f], i = map.faceIndex_[f];
            forceFlux[f] = S[a][i]/rho.value()*Sf[f][a];
        }
        surfaceScalarField::Boundary& bf = forceFlux.boundaryFieldRef();
        forAll(bf, pi)
        {
            forAll(bf[pi], j)
            {
                const label a = map.patchAxis_[pi][j], i = map.patchIndex_[pi][j];
                bf[pi][j] = S[a][i]/rho.value()*Sf.boundaryField()[pi][j][a];
            }
        }
        Kc = dimensionedScalar(Kc.dimensions(), Zero);
        if (implicitDrag)
        {
            // The cell's value: the mean over its interior faces. A wall face is left
            // out: the DEM spreads K on the faces with the trilinear weights of the
            // velocity, and a face on a wall collects from one side only (about half
            // an interior face's K), which would thin the drag of every wall cell.
            scalarField faces(mesh.nCells(), 0.0);
            const labelUList& own = mesh.owner();
            const labelUList& nei = mesh.neighbour();
            for (label f = 0; f < mesh.nInternalFaces(); f++)
            {
                const scalar k = K[map.faceAxis_[f]][map.faceIndex_[f]]/rho.value();
                Kc[own[f]] += k;
                Kc[nei[f]] += k;
                faces[own[f]] += 1;
                faces[nei[f]] += 1;
            }
            forAll(Kc, c)
            {
                Kc[c] /= max(faces[c], 1.0);
            }
        }
    };

    // One fluid step of dt: DPMFoam's PIMPLE loop (UcEqn.H, pEqn.H) with our sources.
    auto fluidStep = [&](scalar dt)
    {
        runTime.setDeltaT(dt, false);  // not shortened to meet write times
        ++runTime;
        alphaf = fvc::interpolate(alpha);
        alphaPhi = alphaf*phi;
        while (pimple.loop())
        {
            fvVectorMatrix UEqn
            (
                alpha()*fvm::ddt(U)
              + fvm::div(alphaPhi, U)
              - fvm::Sp(fvc::div(alphaPhi), U)
              - fvm::laplacian(alpha*nu, U)
              - fvc::div((alpha*nu)*dev2(T(fvc::grad(U))))
              + fvm::Sp(Kc, U)
            );
            UEqn.relax();
            volScalarField rAU(1.0/UEqn.A());
            surfaceScalarField rAUf("Dp", fvc::interpolate(rAU));
            surfaceScalarField phiForces(rAUf*forceFlux);
            if (pimple.momentumPredictor())
            {
                solve
                (
                    UEqn
                 ==
                    fvc::reconstruct
                    (
                        phiForces/rAUf - alphaf*fvc::snGrad(p)*mesh.magSf()
                    )
                );
            }
            while (pimple.correct())
            {
                volVectorField HbyA(constrainHbyA(rAU*UEqn.H(), U, p));
                surfaceScalarField phiHbyA
                (
                    "phiHbyA",
                    fvc::flux(HbyA) + alphaf*rAUf*fvc::ddtCorr(U, phi)
                );
                if (p.needReference())
                {
                    adjustPhi(phiHbyA, U, p);
                }
                phiHbyA += phiForces;
                // The pressure acts as -alpha grad p (set II): its flux coefficient is
                // alphaf rAUf, and alphaf^2 rAUf in the continuity of alpha U.
                const surfaceScalarField alphaRAUf("alphaRAUf", alphaf*rAUf);
                constrainPressure(p, U, phiHbyA, alphaRAUf);
                while (pimple.correctNonOrthogonal())
                {
                    fvScalarMatrix pEqn
                    (
                        fvm::laplacian(alphaf*alphaRAUf, p)
                     ==
                        dAlphadt + fvc::div(alphaf*phiHbyA)
                    );
                    pEqn.setReference(pRefCell, pRefValue);
                    pEqn.solve(mesh.solver(p.select(pimple.finalInnerIter())));
                    if (pimple.finalNonOrthogonalIter())
                    {
                        phi = phiHbyA - pEqn.flux()/alphaf;
                        U = HbyA + rAU*fvc::reconstruct((phiForces - pEqn.flux()/alphaf)/rAUf);
                        U.correctBoundaryConditions();
                    }
                }
            }
        }
        alphaPhi = alphaf*phi;
        // Continuity of the mixture: d(alpha)/dt + div(alpha U) = 0 to the solver tolerance.
        const scalar err = gMax(mag(dAlphadt + fvc::div(alphaPhi))().primitiveField());
        maxContinuityError = max(maxContinuityError, err);
        runTime.write();
    };

    // The sub-steps of one interval: the fewest within maxCo at the flow of its start.
    auto substeps = [&]() -> label
    {
        const scalarField sumPhi(fvc::surfaceSum(mag(phi))().primitiveField());
        const scalar co = 0.5*gMax(sumPhi/mesh.V().field())*run.interval;
        const label m = max(label(1), label(std::ceil(co/maxCo)));
        if (m > maxSubsteps)
        {
            FatalErrorInFunction << "the flow needs " << m << " fluid steps in one"
                << " coupling interval of " << run.interval << " s (Courant number "
                << co << " at the interval; maxSubsteps " << maxSubsteps << ")"
                << exit(FatalError);
        }
        return m;
    };

    using clock = std::chrono::steady_clock;
    const auto start = clock::now();
    double waited = 0.0;
    label fluidSteps = 0;
    int code = 0;
    for (uint64_t k = run.first_step; k < run.steps && code == 0; k++)
    {
        if (run.parallel)
        {
            PlungeFrame* out = fluidFrame(k, run.interval*scalar(k));
            s = plunge_link_send(link, out);
            plunge_frame_free(out);
            if (s != PLUNGE_STATUS_OK) { code = linkFailure("send", s); break; }
        }
        PlungeFrame* in = nullptr;
        const auto w0 = clock::now();
        s = plunge_link_recv(link, &in);
        waited += std::chrono::duration<double>(clock::now() - w0).count();
        if (s != PLUNGE_STATUS_OK) { code = linkFailure("receive", s); break; }
        loadDemFrame(in);
        plunge_frame_free(in);
        const label m = substeps();
        for (label j = 0; j < m; j++)
        {
            fluidStep(run.interval/scalar(m));
        }
        fluidSteps += m;
        if (!run.parallel)
        {
            PlungeFrame* out = fluidFrame(k, run.interval*scalar(k + 1));
            s = plunge_link_send(link, out);
            plunge_frame_free(out);
            if (s != PLUNGE_STATUS_OK) { code = linkFailure("send", s); break; }
        }
        if ((k + 1) % 100 == 0 || k + 1 == run.steps)
        {
            Info<< "coupling step " << label(k + 1) << " of " << label(run.steps)
                << ": t = " << runTime.timeName() << " s, " << m
                << " fluid steps, implicit drag " << (implicitDrag ? "yes" : "no")
                << ", max |U| " << gMax(mag(U)().primitiveField()) << " m/s" << endl;
        }
    }
    const double wall = std::chrono::duration<double>(clock::now() - start).count();
    Info<< "plungeFoam: " << label(run.steps - run.first_step) << " coupling steps ("
        << fluidSteps << " fluid steps) in " << wall << " s wall; waiting for the DEM "
        << waited << " s; max continuity error " << maxContinuityError << " 1/s" << endl;
    if (code != 0)
    {
        plunge_link_abort(link, "the OpenFOAM participant stopped");
        exitWith(code);
    }
    runTime.writeNow();
    s = plunge_link_finish(link, run.steps);
    if (s != PLUNGE_STATUS_OK) exitWith(linkFailure("finish", s));
    return 0;
}
