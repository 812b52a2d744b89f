// An L-bracket with an inside-corner fillet far smaller than the element size (r = 0.03 at
// S = 0.1) and a bolt hole whose ligament to the outer edge is under one element.
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 2.0, 2.0};
Rectangle(2) = {0.5, 0.5, 0, 2.0, 2.0, 0.03}; // rounded: its corner at (0.5, 0.5) is the fillet
Disk(3) = {1.7, 0.25, 0, 0.16};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2, 3}; Delete; }
