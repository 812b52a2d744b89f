// A C-channel whose walls are barely thicker than the element size (0.12 at S = 0.1), with
// small fillets (r = 0.05) at the inner corners and a slot through the web.
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 2.0, 1.0};
Rectangle(2) = {0.12, 0.12, 0, 2.5, 0.76, 0.05}; // the last number rounds its corners
Rectangle(3) = {0.03, 0.35, 0, 0.06, 0.3};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2, 3}; Delete; }
