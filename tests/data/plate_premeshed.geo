// The plate of plate_hole_occ.geo meshed while it loads: an evaluation meshes over the mesh the
// load left, which an evaluation child that cleared its previous mesh could not do again, so
// such a geometry never reuses a child (tests/test_worker_spare.c).
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 3, 2};
Disk(2) = {1.2, 1.0, 0, 0.3};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2}; Delete; }
Mesh.MeshSizeMax = 0.3;
Mesh 2;
