// A clevis plate: a stadium slot, a pin hole a third of an element from the slot's end,
// outer corners rounded at 0.3 S and a notch with 0.4 S radii on the lower edge.
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 2.6, 1.4, 0.03};
Rectangle(2) = {0.3, 0.5, 0, 1.2, 0.4, 0.19};
Disk(3) = {1.95, 0.7, 0, 0.25};
Rectangle(4) = {1.0, -0.2, 0, 0.5, 0.45, 0.04};
Disk(5) = {2.4, 1.2, 0, 0.08};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2:5}; Delete; }
