# Table V: E_inst only.
name: einst
planner: {preset: dgnav, use_esem: false}
