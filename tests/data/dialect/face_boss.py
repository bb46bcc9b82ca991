params = Parameters()
params.add('boss_height', 8.0, min=3.0, max=15.0, semantic_type='boss_height')
params.add('boss_length', 30.0, min=10.0, max=50.0, semantic_type='boss_length')
params.add('boss_width', 20.0, min=8.0, max=35.0, semantic_type='boss_width')
params.add('plate_height', 60.0, min=40.0, max=100.0, semantic_type='overall_width')
params.add('plate_thickness', 6.0, min=3.0, max=12.0, semantic_type='thickness')
params.add('plate_width', 90.0, min=60.0, max=150.0, semantic_type='overall_length')
params.add('slot_depth', 4.0, min=1.5, max=7.5, expression='boss_height * 0.5', semantic_type='slot_depth')
params.add('slot_length', 18.0, min=6.0, max=30.0, expression='boss_length * 0.6', semantic_type='slot_length')
params.add('slot_width', 8.0, min=3.2, max=14.0, expression='boss_width * 0.4', semantic_type='slot_width')

part = Part('sample_0000105', category='face_boss', parameters=params, seed=105, sample_id='sample_0000105', units='mm')
plate = part.plate(name='base', width=params['plate_width'], height=params['plate_height'], thickness=params['plate_thickness'], semantic_type='base_plate')
sketch = part.sketch_on_face(name='boss_outline', target=plate.top_face(), profile='rectangle', width=params['boss_length'], height=params['boss_width'], semantic_type='boss_sketch')
solid = part.extrude_on_face(name='boss', target=plate.top_face(), sketch=sketch, height=params['boss_height'], operation='join', semantic_type='raised_boss')
sketch_2 = part.sketch_on_face(name='slot_outline', target=solid.top_face(), profile='rectangle', width=params['slot_length'], height=params['slot_width'], semantic_type='slot_sketch')
solid_2 = part.extrude_on_face(name='slot', target=solid.top_face(), sketch=sketch_2, depth=params['slot_depth'], operation='cut', semantic_type='boss_slot')

__all__ = ['part']
