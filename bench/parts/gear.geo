// A gear blank: eighteen tooth gaps cut into a disk, their corners rounded at 0.4 S, and a
// keyed bore whose key corner sits close to the bore's arc.
SetFactory("OpenCASCADE");
Disk(1) = {0, 0, 0, 1.2};
For i In {0:17}
  Rectangle(10 + i) = {1.0, -0.06, 0, 0.4, 0.12, 0.04};
  Rotate {{0, 0, 1}, {0, 0, 0}, i * 2 * Pi / 18} { Surface{10 + i}; }
EndFor
Disk(40) = {0, 0, 0, 0.35};
Rectangle(41) = {0.3, -0.06, 0, 0.12, 0.12};
BooleanDifference{ Surface{1}; Delete; }{ Surface{10:27, 40, 41}; Delete; }
