//! Plunge fluid node (porous Navier–Stokes on a staggered MAC grid).
//!
//! Not built yet: the solver arrives with issue 3. This crate exists so that the workspace
//! has its final shape; it exports nothing that claims to solve anything.
