// A fork: two tines 1.2 S thick, the slot between them ending in corner fillets of 0.4 S
// (r = 0.04 at S = 0.1), and a pin hole whose ligament to the outer edge is one element.
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 2.4, 1.2};
Rectangle(2) = {0.6, 0.12, 0, 2.5, 0.96, 0.04}; // rounded: its left corners are the fillets
Disk(3) = {0.2, 0.6, 0, 0.1};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2, 3}; Delete; }
