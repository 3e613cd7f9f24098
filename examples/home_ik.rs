fn main() {
    let arm = bbsea::act::ArmModel::builtin();
    for q in [[0.0, -2.3, 1.6, -0.8708, -1.5708, 0.0], [0.0, -2.5, 2.0, -1.0708, -1.5708, 0.0], [0.0, -2.2, 1.9, -1.2708, -1.5708, 0.0]] {
        let p = arm.fk(&q);
        println!("{q:?} -> {:?} {:?}", p.translation.vector, p.rotation.euler_angles());
    }
}
