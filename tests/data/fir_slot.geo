// A fir-tree slot in a disk rim section (4 x 3): three lobes narrowing downwards, each a
// rounded rectangle cut from the rim, so the slot's lobe corners are fillets of radius 0.2,
// 0.15 and 0.12 (where the peak stress is) and its necks are sharp corners. Meant for a
// target size S = 0.25: every fillet is smaller than S, so a mesh that follows only S cuts
// them by about one edge each.
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 4, 3};
Rectangle(2) = {1.2, 2.0, 0, 1.6, 1.2, 0.2};
Rectangle(3) = {1.5, 1.3, 0, 1.0, 0.9, 0.15};
Rectangle(4) = {1.7, 0.7, 0, 0.6, 0.8, 0.12};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2, 3, 4}; Delete; }
