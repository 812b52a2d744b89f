// A 2 x 2 plate with a centred hole of radius 0.5, cut with an OpenCASCADE boolean whose
// `Delete;` drops the tool and the object (ordinary modelling the .geo check must accept).
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 2, 2};
Disk(2) = {1, 1, 0, 0.5};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2}; Delete; }
Mesh.MeshSizeMax = 0.15;  // options in a .geo have no effect in meshtune (PROTOCOL.md)
