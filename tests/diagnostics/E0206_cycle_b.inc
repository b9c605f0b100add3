import "E0206_import_cycle.pref";
