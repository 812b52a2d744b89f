// An annulus sector of 70 degrees, 0.3 thick (three elements at S = 0.1), with a cooling hole
// close to the inner arc and a tip fillet of r = 0.04 where the outer arc meets a side.
SetFactory("OpenCASCADE");
Disk(1) = {0, 0, 0, 1.5};
Disk(2) = {0, 0, 0, 1.2};
BooleanDifference{ Surface{1}; Delete;}{Surface{2}; Delete;}
// keep the sector between 10 and 80 degrees
Rectangle(4) = {0, 0, 0, 2, 2};
Rotate {{0, 0, 1}, {0, 0, 0}, 10 * Pi / 180} { Surface{4}; }
Rectangle(5) = {0, 0, 0, 2, 2};
Rotate {{0, 0, 1}, {0, 0, 0}, -10 * Pi / 180} { Surface{5}; }
BooleanIntersection{ Surface{1}; Delete;}{Surface{4}; Delete;}
BooleanIntersection{ Surface{1}; Delete;}{Surface{5}; Delete;}
Disk(8) = {1.27 * Cos(45 * Pi / 180), 1.27 * Sin(45 * Pi / 180), 0, 0.045};
BooleanDifference{ Surface{1}; Delete;}{Surface{8}; Delete;}
