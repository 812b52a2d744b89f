// A disk sector with a fir-tree slot: a dovetail from the rim, two lobes each side, corner
// radii 0.04 at S = 0.1. The necks between lobes are about two elements wide.
SetFactory("OpenCASCADE");
Rectangle(1) = {-1.0, 0, 0, 2.0, 1.6};
// the slot, bottom up: root lobe, neck, upper lobe, neck, opening at the rim (y = 1.6)
Rectangle(2) = {-0.32, 0.40, 0, 0.64, 0.18};
Rectangle(3) = {-0.16, 0.58, 0, 0.32, 0.12};
Rectangle(4) = {-0.40, 0.70, 0, 0.80, 0.20};
Rectangle(5) = {-0.22, 0.90, 0, 0.44, 0.15};
Rectangle(6) = {-0.50, 1.05, 0, 1.00, 0.20};
Rectangle(7) = {-0.28, 1.25, 0, 0.56, 0.36};
Disk(8) = {-0.28, 0.49, 0, 0.04};
Disk(9) = {0.28, 0.49, 0, 0.04};
Disk(10) = {-0.36, 0.80, 0, 0.04};
Disk(11) = {0.36, 0.80, 0, 0.04};
Disk(12) = {-0.46, 1.15, 0, 0.04};
Disk(13) = {0.46, 1.15, 0, 0.04};
BooleanDifference{ Surface{1}; Delete;}{Surface{2:13}; Delete;}
