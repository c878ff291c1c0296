use lpv_control::scenario::TimeExpr;
use lpv_model::expr::Expr;
fn small<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> bool {
    std::thread::Builder::new()
        .stack_size(2 << 20)
        .spawn(f)
        .unwrap()
        .join()
        .is_ok()
}
#[test]
fn probe() {
    let which = std::env::var("PROBE").unwrap();
    let n: usize = std::env::var("N").unwrap().parse().unwrap();
    let src = match which.as_str() {
        "parens" => format!("{}q1{}", "(".repeat(n), ")".repeat(n)),
        "neg" => format!("{}1", "-".repeat(n)),
        "sum" => vec!["q1"; n].join("+"),
        "pow" => vec!["q1"; n].join("^"),
        "calls" => format!("{}q1{}", "sin(".repeat(n), ")".repeat(n)),
        _ => panic!(),
    };
    let t = src.replace("q1", "t");
    let s2 = src.clone();
    small(move || {
        let mut r = |name: &str| {
            if name == "q1" {
                Ok(0)
            } else {
                Err("no".to_string())
            }
        };
        let e = Expr::compile(&s2, &mut r);
        eprintln!(
            "design: {:?}",
            e.map(|_| ())
                .map_err(|e| e.to_string().chars().take(100).collect::<String>())
        );
    });
    small(move || {
        let e = TimeExpr::compile(&t, &|_| None);
        eprintln!(
            "time: {:?}",
            e.map(|_| ())
                .map_err(|e| e.chars().take(100).collect::<String>())
        );
    });
}
