import "E0206_import_cycle_three.pref";
prop c;
