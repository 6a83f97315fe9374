/*---------------------------------------------------------------------------*\
    plungeGridMap: which Plunge cell each OpenFOAM cell is, and which Plunge MAC face
    (axis, index, orientation) each OpenFOAM face is, on a blockMesh hex grid equal to
    the Plunge grid (docs/openfoam.md).

    Plunge numbers cells i + nx (j + ny k) and the faces normal to axis a likewise over
    their own dimensions (n with n[a] + 1; fluid-node/src/grid.rs). The map is found from
    the cell and face centres, so it holds whatever order blockMesh chose, and it is
    checked whole: every Plunge cell and face is hit exactly once.
\*---------------------------------------------------------------------------*/

#ifndef plungeGridMap_H
#define plungeGridMap_H

#include "fvCFD.H"

namespace Foam
{

class plungeGridMap
{
public:
    label n_[3];
    scalar origin_[3];
    scalar h_[3];

    //- Plunge cell of each OpenFOAM cell
    labelList cell_;

    //- Axis, Plunge face index and orientation (+1: the face normal is +axis) of each
    //  internal face, and of each face of each patch
    labelList faceAxis_;
    labelList faceIndex_;
    scalarField faceSign_;
    List<labelList> patchAxis_;
    List<labelList> patchIndex_;
    List<scalarField> patchSign_;

    label nCells() const { return n_[0]*n_[1]*n_[2]; }

    label nFaces(label a) const
    {
        label d[3] = {n_[0], n_[1], n_[2]};
        d[a] += 1;
        return d[0]*d[1]*d[2];
    }

    plungeGridMap(const fvMesh& mesh, const label n[3], const scalar o[3], const scalar h[3])
    {
        for (label a = 0; a < 3; a++)
        {
            n_[a] = n[a]; origin_[a] = o[a]; h_[a] = h[a];
        }
        if (mesh.nCells() != nCells())
        {
            FatalErrorInFunction
                << "the mesh has " << mesh.nCells() << " cells, the Plunge grid "
                << n_[0] << " x " << n_[1] << " x " << n_[2] << " = " << nCells()
                << " (constant/plungeDict `cells`): make the mesh with blockMesh from"
                << " the case `plunge foam-case` wrote" << exit(FatalError);
        }
        labelList hits(nCells(), 0);
        cell_.setSize(mesh.nCells());
        forAll(mesh.C(), c)
        {
            const vector& x = mesh.C()[c];
            label idx[3];
            for (label a = 0; a < 3; a++)
            {
                idx[a] = label(std::floor((x[a] - o[a])/h[a]));
                if (idx[a] < 0 || idx[a] >= n[a]
                 || mag(x[a] - (o[a] + (idx[a] + 0.5)*h[a])) > 1e-6*h[a])
                {
                    FatalErrorInFunction
                        << "cell " << c << " at " << x << " is not the centre of a cell"
                        << " of the Plunge grid (constant/plungeDict: origin, spacing,"
                        << " cells)" << exit(FatalError);
                }
            }
            cell_[c] = idx[0] + n[0]*(idx[1] + n[1]*idx[2]);
            hits[cell_[c]]++;
        }
        forAll(hits, i)
        {
            if (hits[i] != 1)
            {
                FatalErrorInFunction << "Plunge cell " << i << " is "
                    << hits[i] << " mesh cells" << exit(FatalError);
            }
        }

        const surfaceVectorField& Sf = mesh.Sf();
        const surfaceVectorField& Cf = mesh.Cf();
        List<labelList> faceHits(3);
        for (label a = 0; a < 3; a++) faceHits[a] = labelList(nFaces(a), 0);

        label nInternal = mesh.nInternalFaces();
        faceAxis_.setSize(nInternal);
        faceIndex_.setSize(nInternal);
        faceSign_.setSize(nInternal);
        for (label f = 0; f < nInternal; f++)
        {
            locate(Sf[f], Cf[f], faceAxis_[f], faceIndex_[f], faceSign_[f]);
            faceHits[faceAxis_[f]][faceIndex_[f]]++;
        }
        const fvBoundaryMesh& bm = mesh.boundary();
        patchAxis_.setSize(bm.size());
        patchIndex_.setSize(bm.size());
        patchSign_.setSize(bm.size());
        forAll(bm, p)
        {
            const fvsPatchVectorField& pS = Sf.boundaryField()[p];
            const fvsPatchVectorField& pC = Cf.boundaryField()[p];
            patchAxis_[p].setSize(pS.size());
            patchIndex_[p].setSize(pS.size());
            patchSign_[p].setSize(pS.size());
            forAll(pS, i)
            {
                locate(pS[i], pC[i], patchAxis_[p][i], patchIndex_[p][i], patchSign_[p][i]);
                faceHits[patchAxis_[p][i]][patchIndex_[p][i]]++;
            }
        }
        for (label a = 0; a < 3; a++)
        {
            forAll(faceHits[a], i)
            {
                if (faceHits[a][i] != 1)
                {
                    FatalErrorInFunction << "Plunge face " << i << " normal to axis "
                        << a << " is " << faceHits[a][i] << " mesh faces"
                        << exit(FatalError);
                }
            }
        }
    }

    //- The Plunge face of a mesh face with area vector S and centre C
    void locate(const vector& S, const vector& C, label& axis, label& index, scalar& sign) const
    {
        axis = 0;
        for (label a = 1; a < 3; a++)
        {
            if (mag(S[a]) > mag(S[axis])) axis = a;
        }
        sign = S[axis] > 0 ? 1.0 : -1.0;
        label idx[3];
        label d[3] = {n_[0], n_[1], n_[2]};
        d[axis] += 1;
        for (label a = 0; a < 3; a++)
        {
            scalar s = (C[a] - origin_[a])/h_[a];
            idx[a] = a == axis ? label(std::floor(s + 0.5)) : label(std::floor(s));
            if (idx[a] < 0 || idx[a] >= d[a])
            {
                FatalErrorInFunction << "a mesh face at " << C
                    << " is outside the Plunge grid" << exit(FatalError);
            }
        }
        index = idx[0] + d[0]*(idx[1] + d[1]*idx[2]);
    }
};

} // End namespace Foam

#endif
