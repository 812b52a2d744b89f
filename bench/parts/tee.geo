// A tee: a web 2 S thick on a flange 2.5 S thick, the two inside corners filleted at
// 0.5 S (r = 0.05 at S = 0.1), and a bolt hole in the flange 0.6 S from its lower edge.
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 2.0, 1.5};
Rectangle(2) = {-1.0, 0.25, 0, 1.9, 2.0, 0.05}; // its lower right corner: the left fillet
Rectangle(3) = {1.1, 0.25, 0, 2.0, 2.0, 0.05};  // its lower left corner: the right fillet
Disk(4) = {0.4, 0.12, 0, 0.06};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2, 3, 4}; Delete; }
