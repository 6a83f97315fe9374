// constant/plungeDict: the Plunge grid this mesh is, its boundary kinds and the fluid
// (written by `plunge foam-case`, docs/openfoam.md).
IOdictionary plungeDict
(
    IOobject
    (
        "plungeDict",
        runTime.constant(),
        mesh,
        IOobject::MUST_READ,
        IOobject::NO_WRITE
    )
);
const dimensionedScalar rho("rho", dimDensity, plungeDict.get<scalar>("density"));
const dimensionedScalar nu
(
    "nu", dimViscosity, plungeDict.get<scalar>("kinematicViscosity")
);

Info<< "Reading field p (kinematic pressure departure p'/rho)\n" << endl;
volScalarField p
(
    IOobject("p", runTime.timeName(), mesh, IOobject::MUST_READ, IOobject::AUTO_WRITE),
    mesh
);

Info<< "Reading field U (interstitial velocity)\n" << endl;
volVectorField U
(
    IOobject("U", runTime.timeName(), mesh, IOobject::MUST_READ, IOobject::AUTO_WRITE),
    mesh
);

surfaceScalarField phi
(
    IOobject("phi", runTime.timeName(), mesh, IOobject::READ_IF_PRESENT, IOobject::AUTO_WRITE),
    fvc::flux(U)
);

// The void fraction of the DEM frames (zero gradient at the walls: the face value is the
// cell's, as fluid-node takes it).
volScalarField alpha
(
    IOobject("alpha", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::AUTO_WRITE),
    mesh,
    dimensionedScalar("one", dimless, 1.0),
    zeroGradientFvPatchScalarField::typeName
);
volScalarField dAlphadt
(
    IOobject("dAlphadt", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE),
    mesh,
    dimensionedScalar(dimless/dimTime, Zero)
);
surfaceScalarField alphaf("alphaf", fvc::interpolate(alpha));
surfaceScalarField alphaPhi("alphaPhi", alphaf*phi);

// The DEM's momentum source as a face force flux (S/rho . Sf, m^3/s^2), and the
// semi-implicit drag coefficient K/rho on the cells (1/s).
surfaceScalarField forceFlux
(
    IOobject("forceFlux", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE),
    mesh,
    dimensionedScalar(dimVelocity*dimArea/dimTime, Zero)
);
forceFlux.setOriented();  // a flux: its sign follows the face normal
volScalarField Kc
(
    IOobject("Kc", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE),
    mesh,
    dimensionedScalar(dimless/dimTime, Zero)
);

label pRefCell = 0;
scalar pRefValue = 0.0;
setRefCell(p, pimple.dict(), pRefCell, pRefValue);
mesh.setFluxRequired(p.name());

scalar maxContinuityError = 0.0;
