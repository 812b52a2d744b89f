// A plate with a row of holes close to its lower edge (ligaments of 0.05 at S = 0.1), one
// hole close to another, and a notch with a sharp corner.
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 3.0, 1.2};
Disk(2) = {0.45, 0.25, 0, 0.2};
Disk(3) = {1.2, 0.25, 0, 0.2};
Disk(4) = {1.66, 0.25, 0, 0.2};
Disk(5) = {2.5, 0.8, 0, 0.12};
Rectangle(6) = {2.2, 0, 0, 0.3, 0.25};
BooleanDifference{ Surface{1}; Delete;}{Surface{2:6}; Delete;}
