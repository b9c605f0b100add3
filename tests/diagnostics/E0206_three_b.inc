import "E0206_three_c.inc";
prop b;
