// A 3 x 2 plate with a hole of radius 0.3 off centre (OpenCASCADE, as from a STEP file).
// Meant for a target size S = 0.2: the hole's circumference is about 9.4 S, so a mesh that
// follows only S spans some 38 degrees per edge round it.
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 3, 2};
Disk(2) = {1.2, 1.0, 0, 0.3};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2}; Delete; }
