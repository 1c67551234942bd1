# Table V: E_sem only.
name: esem
planner: {preset: dgnav, use_einst: false}
